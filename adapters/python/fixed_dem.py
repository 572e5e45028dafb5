#!/usr/bin/env python3
"""A DEM adapter for chimney's coupling protocol, written from docs/protocol.md alone.

It holds every disk of the scene in place: each step it sends the disks where the packing
file puts them, at rest and flagged FIXED, and takes the hydrodynamic forces the LBM
service sends back without moving anything. That is what `dem-adapter serve` does for a
scene whose `coupling.fixed_particles` lists every disk, so the service's outputs of the
two runs are byte-identical (tests/tests/interop_python.rs checks it).

    python3 fixed_dem.py serve SCENE.toml --run-id ID

Needs the iceoryx2 Python bindings of the version the Rust side is built with
(adapters/python/requirements.txt). Exit status 0 when the service ended the run, 1 on
any failure (refused handshake, dead or silent service, unsupported scene), with the
reason on stderr.
"""

import argparse
import ctypes
import math
import os
import signal
import struct
import sys
import time
import tomllib

import iceoryx2 as iox

# --- Constants (docs/protocol.md, "Constants") -----------------------------------------
PROTOCOL_VERSION = 4
NAME_LEN = 32
REASON_LEN = 224
PARTICLE_FIXED = 1
STEP_STOP = 1
STEP_ERROR = 2
STEP_CHECKPOINT = 4
STEP_INTERRUPT = 8
ACCEPTED = 1
MESSAGE_EVENT = 0
HINT_EVENT = 1
BACKEND = "fixed_dem.py"  # announced in the Hello; the service names us by it

# Waiting (docs/protocol.md, "Waiting and liveness").
LIVENESS_SLICE = iox.Duration.from_millis(200)
HANDSHAKE_TIMEOUT_S = 30.0


# --- Messages (docs/protocol.md, "Messages"): ctypes mirrors of the #[repr(C)] types -----
class ParticleState(ctypes.Structure):
    _fields_ = [
        ("x", ctypes.c_double),
        ("y", ctypes.c_double),
        ("vx", ctypes.c_double),
        ("vy", ctypes.c_double),
        ("omega", ctypes.c_double),
        ("radius", ctypes.c_double),
        ("flags", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name():
        return "chimney.ParticleState.v1"


class HydroForce(ctypes.Structure):
    _fields_ = [
        ("fx", ctypes.c_double),
        ("fy", ctypes.c_double),
        ("torque", ctypes.c_double),
    ]

    @staticmethod
    def type_name():
        return "chimney.HydroForce.v1"


class StepHeader(ctypes.Structure):
    _fields_ = [
        ("step", ctypes.c_uint64),
        ("time", ctypes.c_double),
        ("count", ctypes.c_uint64),
        ("flags", ctypes.c_uint64),
        ("reason", ctypes.c_uint8 * REASON_LEN),
    ]

    @staticmethod
    def type_name():
        return "chimney.StepHeader.v3"


class Hello(ctypes.Structure):
    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("capabilities", ctypes.c_uint32),
        ("particle_count", ctypes.c_uint64),
        ("scene_hash", ctypes.c_uint64),
        ("particles_hash", ctypes.c_uint64),
        ("backend", ctypes.c_uint8 * NAME_LEN),
    ]

    @staticmethod
    def type_name():
        return "chimney.Hello.v3"


class HandshakeReply(ctypes.Structure):
    _fields_ = [
        ("accepted", ctypes.c_uint32),
        ("protocol_version", ctypes.c_uint32),
        ("reason", ctypes.c_uint8 * REASON_LEN),
    ]

    @staticmethod
    def type_name():
        return "chimney.HandshakeReply.v1"


for _t, _size, _align in [
    (ParticleState, 56, 8),
    (HydroForce, 24, 8),
    (StepHeader, 256, 8),
    (Hello, 64, 8),
    (HandshakeReply, 232, 4),
]:
    assert ctypes.sizeof(_t) == _size and ctypes.alignment(_t) == _align, _t


def encode_text(text, n):
    """UTF-8, cut at a character boundary to fit `n` bytes, NUL padded."""
    raw = text.encode("utf-8")[:n]
    while raw:
        try:
            raw.decode("utf-8")
            break
        except UnicodeDecodeError:
            raw = raw[:-1]
    return (ctypes.c_uint8 * n)(*raw)


def decode_text(array):
    raw = bytes(array)
    return raw.split(b"\0", 1)[0].decode("utf-8", errors="replace")


def scene_hash(data):
    """FNV-1a 64 of the scene file's bytes."""
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def particles_hash(disks):
    """FNV-1a 64 of the disks' x, y, radius as little-endian IEEE 754 doubles, in id order."""
    return scene_hash(b"".join(struct.pack("<3d", *d) for d in disks))


# --- The scene ------------------------------------------------------------------------
class SceneError(Exception):
    pass


def load_scene(path):
    """What this adapter needs of a coupled scene: the disks, dt, the step timeout."""
    with open(path, "rb") as f:
        data = f.read()
    scene = tomllib.loads(data.decode("utf-8"))
    fluid, dem = scene.get("fluid"), scene.get("dem")
    if fluid is None or dem is None:
        raise SceneError(f"{path}: a coupled scene needs both [fluid] and [dem] tables")
    packing = dem.get("packing_file")
    if packing is None:
        raise SceneError(
            f"{path}: fixed_dem.py reads the disks from `dem.packing_file`; "
            "[dem.deposit] needs the Rust dem-adapter"
        )
    packing = os.path.join(os.path.dirname(os.path.abspath(path)), packing)
    disks = []
    with open(packing, encoding="utf-8") as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            _id, x, y, r = line.split()
            disks.append((float(x), float(y), float(r)))
    coupling = scene.get("coupling", {})
    fixed = set(coupling.get("fixed_particles", []))
    free = [k for k in range(len(disks)) if k not in fixed]
    if free:
        raise SceneError(
            f"{path}: fixed_dem.py holds every disk in place, but `coupling.fixed_particles` "
            f"leaves {len(free)} of {len(disks)} free (first: {free[0]}); list them all, or "
            "use dem-adapter"
        )
    dt = fluid["spacing_m"] / fluid["lattice_speed_m_s"]
    timeout = float(coupling.get("peer_timeout_s", 1.5))
    return data, disks, dt, timeout


# --- The transport --------------------------------------------------------------------
class PeerFailed(Exception):
    """The LBM service died, left, or stopped answering."""


class Interrupted(Exception):
    pass


_terminate = False


def _on_signal(_signum, _frame):
    global _terminate
    _terminate = True


def process_running(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            state = f.read().rsplit(")", 1)[1].split()[0]
        return state not in ("Z", "X")
    except (OSError, IndexError):
        return False


class AdapterEnd:
    """The adapter's end of run `run_id`: the eight services of docs/protocol.md."""

    def __init__(self, run_id):
        self.prefix = f"chimney/{run_id}/"
        self.node = (
            iox.NodeBuilder.new()
            .name(iox.NodeName.new(self.prefix + "adapter"))
            .signal_handling_mode(iox.SignalHandlingMode.Disabled)
            .create(iox.ServiceType.Ipc)
        )
        self.hello_svc = self._fixed("hello", Hello)
        self.reply_svc = self._fixed("reply", HandshakeReply)
        self.particles_svc = self._slice("particles", ParticleState)
        self.forces_svc = self._slice("forces", HydroForce)
        self.stop_out_svc = self._fixed("stop-from-adapter", StepHeader)
        self.stop_in_svc = self._fixed("stop-from-service", StepHeader)
        self.wake_out_svc = self._event("wake-service")
        self.wake_in_svc = self._event("wake-adapter")

        self.hello_pub = self.hello_svc.publisher_builder().max_loaned_samples(1).create()
        self.reply_sub = self.reply_svc.subscriber_builder().create()
        self.states_pub = (
            self.particles_svc.publisher_builder()
            .initial_max_slice_len(1)
            .allocation_strategy(iox.AllocationStrategy.PowerOfTwo)
            .max_loaned_samples(1)
            .create()
        )
        self.forces_sub = self.forces_svc.subscriber_builder().create()
        self.stop_pub = self.stop_out_svc.publisher_builder().max_loaned_samples(1).create()
        self.stop_sub = self.stop_in_svc.subscriber_builder().create()
        self.notifier = self.wake_out_svc.notifier_builder().create()
        self.listener = self.wake_in_svc.listener_builder().create()
        self.peer = []  # (node id value, pid) of the service once seen

    def _fixed(self, suffix, t):
        return (
            self.node.service_builder(iox.ServiceName.new(self.prefix + suffix))
            .publish_subscribe(t)
            .max_publishers(1)
            .max_subscribers(1)
            .max_nodes(2)
            .history_size(0)
            .subscriber_max_buffer_size(2)
            .subscriber_max_borrowed_samples(1)
            .open_or_create()
        )

    def _slice(self, suffix, t):
        return (
            self.node.service_builder(iox.ServiceName.new(self.prefix + suffix))
            .publish_subscribe(iox.Slice[t])
            .user_header(StepHeader)
            .max_publishers(1)
            .max_subscribers(1)
            .max_nodes(2)
            .history_size(0)
            .subscriber_max_buffer_size(2)
            .subscriber_max_borrowed_samples(1)
            .open_or_create()
        )

    def _event(self, suffix):
        return (
            self.node.service_builder(iox.ServiceName.new(self.prefix + suffix))
            .event()
            .max_notifiers(1)
            .max_listeners(1)
            .max_nodes(2)
            .open_or_create()
        )

    def close(self):
        for port in (
            self.hello_pub,
            self.reply_sub,
            self.states_pub,
            self.forces_sub,
            self.stop_pub,
            self.stop_sub,
            self.notifier,
            self.listener,
        ):
            port.delete()

    def peer_ports_ready(self):
        return (
            self.hello_svc.dynamic_config.number_of_subscribers >= 1
            and self.particles_svc.dynamic_config.number_of_subscribers >= 1
            and self.stop_out_svc.dynamic_config.number_of_subscribers >= 1
            and self.wake_out_svc.dynamic_config.number_of_listeners >= 1
        )

    def learn_peer(self):
        # Looking for samples connects a subscriber to the peer's publisher (maps its
        # memory), so that a stop or reply the peer sends just before it exits is kept.
        for sub in (self.reply_sub, self.forces_sub, self.stop_sub):
            sub.has_samples()
        if self.peer:
            return
        own = self.node.id.value
        for state in self.forces_svc.nodes:
            if isinstance(state, iox.NodeState.Alive) and state._0.id.value != own:
                d = state._0.details
                self.peer.append((state._0.id.value, d.process_id if d else None))

    def check_peer(self):
        """None while the service is alive (or not seen yet); else why it is not."""
        own, alive, died = self.node.id.value, False, False
        known = {i for i, _ in self.peer}
        for state in self.forces_svc.nodes:
            if isinstance(state, iox.NodeState.Alive):
                nid = state._0.id.value
                if nid != own and (not known or nid in known):
                    alive = True
            elif isinstance(state, iox.NodeState.Dead):
                if not known or state._0.id.value in known:
                    died = True
                try:
                    state._0.try_remove_stale_resources()
                except Exception:  # another process cleans it already
                    pass
        if died:
            return "died: its process ended without sending a stop"
        if alive or not self.peer:
            return None
        if any(pid is not None and process_running(pid) for _, pid in self.peer):
            return "closed the connection without sending a stop"
        return "died: its process ended without sending a stop"

    def wait_for(self, poll, timeout_s, despite_signal=False):
        """Polls `poll` until it yields, sleeping on the wake-up event in liveness slices
        and checking the service after every slice that nothing woke. SIGINT/SIGTERM ends
        the wait at once, or with `despite_signal` only where `timeout_s` passes."""
        start = time.monotonic()
        while True:
            got = poll()
            if got is not None:
                return got
            if _terminate and not despite_signal:
                raise Interrupted()
            try:
                woke = bool(self.listener.timed_wait(LIVENESS_SLICE))
            except iox.ListenerWaitError:  # a signal ended the sleep: look again
                woke = False
            got = poll()
            if got is not None:
                return got
            if not woke:
                why = self.check_peer()
                if why is not None:
                    got = poll()  # a stop sent just before the exit
                    if got is not None:
                        return got
                    raise PeerFailed(f"the LBM service {why}")
                waited = time.monotonic() - start
                if waited >= timeout_s:
                    if _terminate:
                        raise Interrupted()
                    if not self.peer:
                        raise PeerFailed(
                            f"the LBM service did not connect within {waited:.1f} s "
                            "(is it running, with the same run id?)"
                        )
                    raise PeerFailed(
                        f"the LBM service stopped answering: nothing received for "
                        f"{waited:.1f} s (timeout)"
                    )

    def notify(self, event=MESSAGE_EVENT):
        self.notifier.notify_with_custom_event_id(iox.EventId.new(event))

    def send_hello(self, hello):
        self.hello_pub.send_copy(hello)
        self.notify()

    def recv_reply(self, timeout_s):
        def poll():
            sample = self.reply_sub.receive()
            if sample is None:
                return None
            reply = HandshakeReply.from_buffer_copy(sample.payload().contents)
            sample.delete()
            return reply

        reply = self.wait_for(poll, timeout_s)
        self.learn_peer()
        return reply

    def send_states(self, header, states):
        sample = self.states_pub.loan_slice_uninit(header.count)
        sample.user_header()[0] = header  # a copy into shared memory
        ctypes.memmove(sample.payload_ptr, states, ctypes.sizeof(states))
        sample.assume_init().send()
        self.notify()

    def send_stop(self, step, time_s, error, reason):
        header = StepHeader(
            step=step,
            time=time_s,
            count=0,
            flags=STEP_STOP | (STEP_ERROR if error else 0),
            reason=encode_text(reason, REASON_LEN),
        )
        self.stop_pub.send_copy(header)
        self.notify()

    def recv_forces(self, forces, timeout_s):
        """The header of the next message from the service: forces (copied into `forces`)
        or a stop. After SIGINT/SIGTERM it waits on: the service still answers the states
        sent, flagged INTERRUPT, with forces or with its stop."""

        def poll():
            sample = self.forces_sub.receive()
            if sample is not None:
                header = StepHeader.from_buffer_copy(sample.user_header().contents)
                # The element count is the header's (or iceoryx2's
                # `header.number_of_elements`): in the 0.10 bindings
                # `sample.payload().len()` is the payload's size in bytes.
                n = sample.header.number_of_elements
                if header.count != n or n != len(forces):
                    sample.delete()
                    raise PeerFailed(
                        f"the LBM service sent {n} forces with header count "
                        f"{header.count}, expected {len(forces)}"
                    )
                ctypes.memmove(forces, sample.payload_ptr, ctypes.sizeof(forces))
                sample.delete()
                return header
            sample = self.stop_sub.receive()
            if sample is None:
                return None
            header = StepHeader.from_buffer_copy(sample.payload().contents)
            sample.delete()
            if not header.flags & STEP_STOP:
                raise PeerFailed("the LBM service sent a message on the stop channel without STOP")
            return header

        return self.wait_for(poll, timeout_s, despite_signal=True)


# --- The exchange ---------------------------------------------------------------------
def serve(scene_path, run_id):
    data, disks, dt, step_timeout = load_scene(scene_path)
    end = AdapterEnd(run_id)
    try:
        return exchange(end, data, disks, dt, step_timeout)
    finally:
        end.close()


def exchange(end, data, disks, dt, step_timeout):
    n = len(disks)
    # Wait for the service's receiving ports: nothing is kept for late subscribers.
    end.wait_for(lambda: True if end.peer_ports_ready() else None, HANDSHAKE_TIMEOUT_S)
    end.learn_peer()
    end.send_hello(
        Hello(
            protocol_version=PROTOCOL_VERSION,
            capabilities=0,
            particle_count=n,
            scene_hash=scene_hash(data),
            particles_hash=particles_hash(disks),
            backend=encode_text(BACKEND, NAME_LEN),
        )
    )
    reply = end.recv_reply(HANDSHAKE_TIMEOUT_S)
    if reply.accepted != ACCEPTED:
        raise PeerFailed(
            f"the LBM service refused this adapter at the handshake: "
            f"{decode_text(reply.reason)}"
        )
    states = (ParticleState * n)(
        *[ParticleState(x=x, y=y, radius=r, flags=PARTICLE_FIXED) for x, y, r in disks]
    )
    forces = (HydroForce * n)()
    step = 0
    while True:
        time_s = step * dt
        # After SIGINT/SIGTERM the states say so, and the service ends the run as on its
        # own interrupt (docs/protocol.md, "End of run and stops").
        flags = STEP_INTERRUPT if _terminate else 0
        end.send_states(StepHeader(step=step, time=time_s, count=n, flags=flags), states)
        try:
            header = end.recv_forces(forces, step_timeout)
        except Interrupted:
            # Interrupted, and the service did not end the run within the step timeout.
            end.send_stop(step, time_s, False, "interrupted (SIGINT/SIGTERM)")
            print(f"fixed_dem.py: interrupted after {step} steps", file=sys.stderr)
            return 0
        if header.flags & STEP_STOP:
            reason = decode_text(header.reason)
            if header.flags & STEP_ERROR:
                raise PeerFailed(f"the LBM service stopped the run at step {header.step}: {reason}")
            print(f"fixed_dem.py: served {step} coupling steps: {reason}", file=sys.stderr)
            return 0
        if header.step != step:
            end.send_stop(step, time_s, True, f"forces of step {header.step}, expected {step}")
            raise PeerFailed(f"the LBM service sent step {header.step}, expected step {step}")
        if header.flags & STEP_CHECKPOINT:
            reason = "fixed_dem.py cannot write checkpoints (it announced no CAN_CHECKPOINT)"
            end.send_stop(step + 1, (step + 1) * dt, True, reason)
            raise PeerFailed(reason)
        bad = next(
            (k for k, f in enumerate(forces) if not all(map(math.isfinite, (f.fx, f.fy, f.torque)))),
            None,
        )
        if bad is not None:
            reason = f"hydrodynamic force on particle {bad} is not finite at step {step}"
            end.send_stop(step, time_s, True, reason)
            raise PeerFailed(reason)
        # Every disk is held: nothing moves, the states stay as they are.
        step += 1


def main(argv):
    parser = argparse.ArgumentParser(prog="fixed_dem.py", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    s = sub.add_parser("serve", help="serve one coupled run of SCENE over the protocol")
    s.add_argument("scene")
    s.add_argument("--run-id", required=True)
    args = parser.parse_args(argv)
    signal.signal(signal.SIGINT, _on_signal)
    signal.signal(signal.SIGTERM, _on_signal)
    try:
        return serve(args.scene, args.run_id)
    except (SceneError, PeerFailed, Interrupted, OSError, KeyError, ValueError) as e:
        what = "interrupted (SIGINT/SIGTERM)" if isinstance(e, Interrupted) else str(e)
        print(f"fixed_dem.py: {what}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
