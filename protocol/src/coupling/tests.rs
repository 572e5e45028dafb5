//! Protocol logic over the in-process transport: handshake, refusals, the step exchange,
//! stops and the failures a transport reports.

use std::thread;
use std::time::Duration;

use super::*;
use crate::messages::scene_hash;
use crate::transport::in_process::{pair, InProcess};

const HASH: u64 = 0x1234_5678_9abc_def0;
const PARTICLES: u64 = 0x0a11_d15c_0000_0001;

fn timeouts() -> Timeouts {
    Timeouts {
        handshake: Duration::from_secs(5),
        step: Duration::from_secs(5),
    }
}

fn sides() -> (
    ServiceSide<InProcess<ServiceRole>>,
    AdapterSide<InProcess<AdapterRole>>,
) {
    let (s, a) = pair();
    (
        ServiceSide::new(s, timeouts()),
        AdapterSide::new(a, timeouts()),
    )
}

type Outcome = (
    Result<PeerInfo, HandshakeError>,
    Result<ServiceInfo, HandshakeError>,
    ServiceSide<InProcess<ServiceRole>>,
    AdapterSide<InProcess<AdapterRole>>,
);

fn expected(n: usize) -> Expected {
    Expected {
        particle_count: n,
        scene_hash: HASH,
        particles_hash: PARTICLES,
        checkpoints: false,
    }
}

/// Runs the adapter's announce in a thread and the service's handshake here.
fn handshake_with(hello: Hello, expect: Expected) -> Outcome {
    let (mut service, mut adapter) = sides();
    let t = thread::spawn(move || {
        let r = adapter.announce(&hello);
        (r, adapter)
    });
    let s = service.handshake(&expect);
    let (a, adapter) = t.join().expect("adapter thread");
    (s, a, service, adapter)
}

#[test]
fn handshake_accepts_matching_hello() {
    let (s, a, _, _) = handshake_with(Hello::new("cell-list", 3, HASH, PARTICLES), expected(3));
    let info = s.expect("service accepts");
    assert_eq!(
        info,
        PeerInfo {
            protocol_version: PROTOCOL_VERSION,
            backend: "cell-list".into(),
            particle_count: 3,
            scene_hash: HASH,
            particles_hash: PARTICLES,
            can_checkpoint: false,
        }
    );
    assert_eq!(
        a.expect("adapter accepted").protocol_version,
        PROTOCOL_VERSION
    );
}

#[test]
fn handshake_refuses_an_adapter_that_cannot_checkpoint_when_checkpoints_are_asked_for() {
    let ask = Expected {
        checkpoints: true,
        ..expected(3)
    };
    let (s, a, _, _) = handshake_with(Hello::new("cell-list", 3, HASH, PARTICLES), ask);
    assert!(matches!(
        s,
        Err(HandshakeError::Refused(Refusal::NoCheckpoints))
    ));
    match a {
        Err(HandshakeError::RefusedByService { reason }) => {
            assert!(reason.contains("--checkpoint-dir"), "{reason}")
        }
        other => panic!("adapter got {other:?}"),
    }
    let able = Hello::new("cell-list", 3, HASH, PARTICLES).with_capabilities(Hello::CAN_CHECKPOINT);
    let (s, _, _, _) = handshake_with(able, ask);
    assert!(s.expect("accepted").can_checkpoint);
}

/// The CHECKPOINT flag of the forces reaches the adapter; ordinary forces do not carry it.
#[test]
fn checkpoint_flag_travels_with_the_forces() {
    let (s, a, mut service, mut adapter) =
        handshake_with(Hello::new("cell-list", 1, HASH, PARTICLES), expected(1));
    s.expect("service");
    a.expect("adapter");
    let mut states = [ParticleState::default()];
    let mut forces = [HydroForce::default()];
    for (step, flag) in [(0, false), (1, true), (2, false)] {
        adapter.send_states(step, 0.0, &states).expect("states");
        service.recv_states(&mut states).expect("recv states");
        service
            .send_forces_with(step, 0.0, &forces, flag)
            .expect("forces");
        match adapter.recv_forces(&mut forces).expect("recv forces") {
            Incoming::Step(info) => assert_eq!((info.step, info.checkpoint), (step, flag)),
            other => panic!("{other:?}"),
        }
    }
}

#[test]
fn handshake_refuses_other_protocol_version() {
    let mut hello = Hello::new("rapier", 3, HASH, PARTICLES);
    hello.protocol_version = PROTOCOL_VERSION + 1;
    let (s, a, _, _) = handshake_with(hello, expected(3));
    assert!(matches!(
        s,
        Err(HandshakeError::Refused(Refusal::Version { service, adapter }))
            if service == PROTOCOL_VERSION && adapter == PROTOCOL_VERSION + 1
    ));
    match a {
        Err(HandshakeError::RefusedByService { reason }) => {
            assert!(reason.contains("protocol version mismatch"), "{reason}")
        }
        other => panic!("adapter got {other:?}"),
    }
}

#[test]
fn handshake_refuses_other_particle_count() {
    let (s, a, _, _) = handshake_with(Hello::new("rapier", 4, HASH, PARTICLES), expected(3));
    assert!(matches!(
        s,
        Err(HandshakeError::Refused(Refusal::ParticleCount {
            service: 3,
            adapter: 4
        }))
    ));
    match a {
        Err(HandshakeError::RefusedByService { reason }) => {
            assert!(reason.contains("particle count mismatch") && reason.contains('4'))
        }
        other => panic!("adapter got {other:?}"),
    }
}

#[test]
fn handshake_refuses_other_scene() {
    let other = scene_hash(b"[fluid]\nnu_m2_per_s = 1e-6\n");
    let (s, a, _, _) = handshake_with(Hello::new("rapier", 3, other, PARTICLES), expected(3));
    assert!(matches!(
        s,
        Err(HandshakeError::Refused(Refusal::SceneHash { service: HASH, adapter })) if adapter == other
    ));
    match a {
        Err(HandshakeError::RefusedByService { reason }) => {
            assert!(reason.contains("scene mismatch"), "{reason}")
        }
        other => panic!("adapter got {other:?}"),
    }
}

/// Same scene and count, other particle data (a packing with one disk moved): refused,
/// and both sides are told that the particles differ.
#[test]
fn handshake_refuses_other_particles() {
    let moved = crate::messages::particles_hash([[0.01, 0.02, 0.004], [0.03, 0.02, 0.005]]);
    let (s, a, _, _) = handshake_with(Hello::new("rapier", 3, HASH, moved), expected(3));
    assert!(matches!(
        s,
        Err(HandshakeError::Refused(Refusal::Particles { service: PARTICLES, adapter })) if adapter == moved
    ));
    match a {
        Err(HandshakeError::RefusedByService { reason }) => assert!(
            reason.contains("different particles") && reason.contains("same scene and packing"),
            "{reason}"
        ),
        other => panic!("adapter got {other:?}"),
    }
}

#[test]
fn refusal_reasons_fit_the_reply() {
    // The longest reason must not be cut in the fixed-size reply.
    let r = Refusal::SceneHash {
        service: u64::MAX,
        adapter: u64::MAX,
    }
    .to_string();
    assert!(
        r.len() <= crate::messages::REASON_LEN,
        "{} bytes: {r}",
        r.len()
    );
    let r = Refusal::ParticleCount {
        service: usize::MAX,
        adapter: u64::MAX,
    }
    .to_string();
    assert!(
        r.len() <= crate::messages::REASON_LEN,
        "{} bytes: {r}",
        r.len()
    );
    let r = Refusal::Particles {
        service: u64::MAX,
        adapter: u64::MAX,
    }
    .to_string();
    assert!(
        r.len() <= crate::messages::REASON_LEN,
        "{} bytes: {r}",
        r.len()
    );
}

fn state(i: usize, step: u64) -> ParticleState {
    let f = i as f64 + step as f64 * 1e-3;
    ParticleState {
        x: f,
        y: -f,
        vx: 0.5 * f,
        vy: 1.0 / (1.0 + f),
        omega: f.sin(),
        radius: 1e-3,
        flags: (i % 2) as u64,
    }
}

/// Forces with awkward bit patterns: signed zero, subnormals, NaN with payload, extremes.
fn force(i: usize, step: u64) -> HydroForce {
    let special = [
        -0.0,
        f64::MIN_POSITIVE / 3.0,
        f64::from_bits(0x7ff8_0000_dead_beef),
        f64::MAX,
        -f64::MIN_POSITIVE,
    ];
    HydroForce {
        fx: special[(i + step as usize) % special.len()],
        fy: (i as f64 * 0.1 + step as f64).sqrt() * 1e-7,
        torque: -(i as f64) * 1e-12 / 3.0,
    }
}

#[test]
fn multi_step_exchange_is_bit_identical_and_ends_with_stop() {
    const N: usize = 257;
    const STEPS: u64 = 50;
    let (mut service, mut adapter) = sides();
    let t = thread::spawn(move || -> Vec<Vec<HydroForce>> {
        adapter
            .announce(&Hello::new("cell-list", N, HASH, PARTICLES))
            .expect("accepted");
        let mut got = Vec::new();
        let mut forces = vec![HydroForce::default(); N];
        let mut step = 10; // a run restarted from a checkpoint at step 10
        loop {
            let states: Vec<_> = (0..N).map(|i| state(i, step)).collect();
            adapter
                .send_states(step, step as f64 * 1e-4, &states)
                .expect("send states");
            match adapter.recv_forces(&mut forces).expect("recv forces") {
                Incoming::Step(h) => {
                    assert_eq!(h.step, step);
                    got.push(forces.clone());
                }
                Incoming::Stopped(stop) => {
                    assert_eq!(stop.peer, Side::Service);
                    assert!(!stop.error);
                    assert_eq!(stop.reason, "end of run");
                    assert_eq!(stop.step, 10 + STEPS);
                    return got;
                }
            }
            step += 1;
        }
    });
    service.handshake(&expected(N)).expect("handshake");
    let mut states = vec![ParticleState::default(); N];
    let mut sent = Vec::new();
    for k in 0..=STEPS {
        let Incoming::Step(h) = service.recv_states(&mut states).expect("states") else {
            panic!("adapter stopped");
        };
        assert_eq!(h.step, 10 + k);
        assert_eq!(h.time, h.step as f64 * 1e-4);
        for (i, s) in states.iter().enumerate() {
            assert_eq!(*s, state(i, h.step));
        }
        if k == STEPS {
            service
                .stop(h.step, h.time, false, "end of run")
                .expect("stop");
            break;
        }
        let forces: Vec<_> = (0..N).map(|i| force(i, h.step)).collect();
        service
            .send_forces(h.step, h.time, &forces)
            .expect("forces");
        sent.push(forces);
    }
    let got = t.join().expect("adapter thread");
    assert_eq!(got.len(), sent.len());
    for (g, s) in got.iter().zip(&sent) {
        for (a, b) in g.iter().zip(s) {
            assert_eq!(
                [a.fx.to_bits(), a.fy.to_bits(), a.torque.to_bits()],
                [b.fx.to_bits(), b.fy.to_bits(), b.torque.to_bits()]
            );
        }
    }
    // After the stop the driver refuses to go on.
    assert!(matches!(
        service.recv_states(&mut states),
        Err(StepError::NotRunning(_))
    ));
}

#[test]
fn adapter_error_stop_reaches_service() {
    let (_, _, mut service, mut adapter) =
        handshake_with(Hello::new("rapier", 2, HASH, PARTICLES), expected(2));
    adapter
        .send_states(0, 0.0, &[state(0, 0), state(1, 0)])
        .expect("send");
    let mut states = [ParticleState::default(); 2];
    assert!(matches!(
        service.recv_states(&mut states),
        Ok(Incoming::Step(_))
    ));
    service
        .send_forces(0, 0.0, &[force(0, 0), force(1, 0)])
        .expect("forces");
    let mut forces = [HydroForce::default(); 2];
    adapter.recv_forces(&mut forces).expect("forces");
    adapter
        .stop(1, 1e-4, true, "particle 1 moved 0.7 h in one step")
        .expect("stop");
    match service.recv_states(&mut states) {
        Ok(Incoming::Stopped(s)) => {
            assert_eq!(s.peer, Side::Adapter);
            assert!(s.error);
            assert_eq!(
                (s.step, s.reason.as_str()),
                (1, "particle 1 moved 0.7 h in one step")
            );
        }
        other => panic!("service got {other:?}"),
    }
}

/// SIGINT/SIGTERM to the adapter alone: its next states carry INTERRUPT, and it still
/// receives the forces of the step it sent (a plain receive ends on the termination,
/// [`despite_termination`] waits on) and then the service's stop.
#[test]
fn interrupted_adapter_flags_its_states_and_waits_for_the_stop() {
    let (_, _, mut service, mut adapter) =
        handshake_with(Hello::new("rapier", 1, HASH, PARTICLES), expected(1));
    let (mut states, mut forces) = ([ParticleState::default(); 1], [HydroForce::default(); 1]);
    adapter.send_states(0, 0.0, &[state(0, 0)]).expect("send");
    match service.recv_states(&mut states) {
        Ok(Incoming::Step(info)) => assert!(!info.interrupt),
        other => panic!("service got {other:?}"),
    }
    adapter.transport().termination_handle().request();
    assert!(matches!(
        adapter.recv_forces(&mut forces),
        Err(StepError::Transport(TransportError::TerminationRequested))
    ));
    let service = thread::spawn(move || {
        thread::sleep(Duration::from_millis(30));
        service.send_forces(0, 0.0, &[force(0, 0)]).expect("forces");
        match service.recv_states(&mut states) {
            Ok(Incoming::Step(info)) => assert!(info.interrupt && info.step == 1),
            other => panic!("service got {other:?}"),
        }
        service
            .stop(1, 1e-4, false, "interrupted (SIGINT/SIGTERM)")
            .expect("stop");
    });
    let limit = Duration::from_secs(5);
    let got = despite_termination(limit, || adapter.recv_forces(&mut forces));
    assert!(
        matches!(got, Ok(Incoming::Step(StepInfo { step: 0, .. }))),
        "{got:?}"
    );
    adapter.send_states(1, 1e-4, &[state(0, 1)]).expect("send");
    match despite_termination(limit, || adapter.recv_forces(&mut forces)) {
        Ok(Incoming::Stopped(stop)) => assert!(!stop.error && stop.reason.contains("interrupted")),
        other => panic!("adapter got {other:?}"),
    }
    service.join().expect("service thread");
}

#[test]
fn out_of_order_and_misuse_are_errors() {
    let (_, _, mut service, mut adapter) =
        handshake_with(Hello::new("rapier", 1, HASH, PARTICLES), expected(1));
    let mut forces = [HydroForce::default(); 1];
    assert!(matches!(
        adapter.recv_forces(&mut forces),
        Err(StepError::NotRunning(_))
    ));
    assert!(matches!(
        adapter.send_states(0, 0.0, &[]),
        Err(StepError::BufferLength {
            len: 0,
            particle_count: 1
        })
    ));
    adapter.send_states(5, 0.0, &[state(0, 5)]).expect("send");
    let mut states = [ParticleState::default(); 1];
    service.recv_states(&mut states).expect("recv");
    assert!(matches!(
        service.send_forces(6, 0.0, &forces),
        Err(StepError::OutOfOrder {
            from: Side::Service,
            expected: 5,
            received: 6
        })
    ));
    service.send_forces(5, 0.0, &forces).expect("forces");
    adapter.recv_forces(&mut forces).expect("forces");
    assert!(matches!(
        adapter.send_states(7, 0.0, &[state(0, 7)]),
        Err(StepError::OutOfOrder {
            from: Side::Adapter,
            expected: 6,
            received: 7
        })
    ));
    // A peer that skips a step (here the raw transport under the driver) is caught.
    let mut raw = adapter.into_transport();
    raw.send_step(&StepHeader::step(7, 0.0, 1), &[state(0, 7)])
        .expect("raw send");
    assert!(matches!(
        service.recv_states(&mut states),
        Err(StepError::OutOfOrder {
            from: Side::Adapter,
            expected: 6,
            received: 7
        })
    ));
}

#[test]
fn wrong_payload_length_from_peer_is_reported() {
    let (_, _, mut service, adapter) =
        handshake_with(Hello::new("rapier", 2, HASH, PARTICLES), expected(2));
    let mut raw = adapter.into_transport();
    raw.send_step(&StepHeader::step(0, 0.0, 3), &[state(0, 0); 3])
        .expect("raw send");
    let mut states = [ParticleState::default(); 2];
    assert!(matches!(
        service.recv_states(&mut states),
        Err(StepError::Adapter {
            source: TransportError::PayloadLength {
                peer: Side::Adapter,
                expected: 2,
                received: 3
            },
            ..
        })
    ));
}

#[test]
fn dropped_peer_silent_peer_and_termination_are_reported() {
    // Dropped: the adapter's end goes away mid-run.
    let (_, _, mut service, adapter) =
        handshake_with(Hello::new("rapier", 1, HASH, PARTICLES), expected(1));
    drop(adapter);
    let mut states = [ParticleState::default(); 1];
    let err = service.recv_states(&mut states).unwrap_err();
    assert!(
        matches!(
            &err,
            StepError::Adapter {
                source: TransportError::PeerGone {
                    peer: Side::Adapter
                },
                backend,
            } if backend == "rapier"
        ),
        "{err:?}"
    );
    assert_eq!(
        err.to_string(),
        "the DEM adapter (backend \"rapier\") closed the connection without sending a stop"
    );

    // Silent: the service never answers.
    let (s, a) = pair();
    let short = Timeouts {
        handshake: Duration::from_millis(50),
        step: Duration::from_millis(50),
    };
    let mut adapter = AdapterSide::new(a, short);
    let err = adapter
        .announce(&Hello::new("rapier", 1, HASH, PARTICLES))
        .unwrap_err();
    assert!(
        matches!(err, HandshakeError::Transport(TransportError::NoPeer { peer: Side::Service, waited }) if waited >= short.handshake),
        "{err:?}"
    );
    assert!(err.to_string().contains("LBM service"), "{err}");

    // Termination requested while waiting (on a fresh pair: the silent run's hello is
    // still queued for `s`, and a message already there is taken despite termination).
    drop(s);
    let (s, _a) = pair();
    let mut service = ServiceSide::new(s, timeouts());
    service.transport().termination_handle().request();
    assert!(service.termination_requested());
    assert!(matches!(
        service.handshake(&expected(1)),
        Err(HandshakeError::Transport(
            TransportError::TerminationRequested
        ))
    ));
    assert!(matches!(
        service.handshake(&expected(1)),
        Err(HandshakeError::AlreadyDone)
    ));
}
