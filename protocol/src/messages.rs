//! The messages of the coupling, as they lie in shared memory.
//!
//! Every type is `#[repr(C)]`, holds only plain numbers and fixed-size byte arrays (no
//! pointers, no implicit padding), derives iceoryx2's [`ZeroCopySend`] and carries an
//! explicit, versioned type name. iceoryx2 compares type name, size and alignment when a
//! process opens a service, so a peer built from a different layout is refused at
//! `open` instead of reading garbage; the static assertions at the bottom of this file pin
//! size and alignment here, so that a change of layout is a deliberate change of version.
//!
//! All quantities are SI and, the simulation being 2D, per unit depth (see
//! [`crate::coupling`] for the exchange in which they travel).

use iceoryx2::prelude::ZeroCopySend;

/// Version of the coupling protocol announced in the handshake. Bump it with every change
/// of message layout or of the exchange, together with the `.vN` suffix of the changed
/// type names. Version 2 added checkpoints: [`StepHeader::CHECKPOINT`] and
/// [`Hello::capabilities`]; version 3 the particle data to the handshake:
/// [`Hello::particles_hash`]; version 4 the adapter's interrupt:
/// [`StepHeader::INTERRUPT`].
pub const PROTOCOL_VERSION: u32 = 4;

/// Length of the fixed byte array holding a backend name (UTF-8, NUL padded).
pub const NAME_LEN: usize = 32;

/// Length of the fixed byte arrays holding a reason text (UTF-8, NUL padded).
pub const REASON_LEN: usize = 224;

/// Kinematics of one disk at the start of a coupling step, sent DEM → LBM.
///
/// Velocities are *sampled* quantities: the LBM evaluates them where it needs them (the
/// solid velocity `v + ω × (x − X)` at each covered cell) and nothing has to be conserved
/// when they are mapped.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("chimney.ParticleState.v1")]
#[repr(C)]
pub struct ParticleState {
    /// Centre, x (m).
    pub x: f64,
    /// Centre, y (m).
    pub y: f64,
    /// Translational velocity, x (m/s).
    pub vx: f64,
    /// Translational velocity, y (m/s).
    pub vy: f64,
    /// Angular velocity, counter-clockwise positive (rad/s).
    pub omega: f64,
    /// Radius of the disk (m); the LBM applies its hydraulic factor itself.
    pub radius: f64,
    /// Bit set of [`ParticleState::FIXED`] and future flags; unknown bits must be zero.
    pub flags: u64,
}

impl ParticleState {
    /// The particle is held in place by the DEM; the fluid still measures its force.
    pub const FIXED: u64 = 1;

    /// Whether [`ParticleState::FIXED`] is set.
    pub fn is_fixed(&self) -> bool {
        self.flags & Self::FIXED != 0
    }
}

/// Hydrodynamic load on one disk over one coupling step, sent LBM → DEM.
///
/// Forces are *conserved* quantities: they are the momentum the fluid exchanged with the
/// disk, summed over the covered cells, and the DEM applies them unchanged (bit for bit) for
/// all `N_sub` sub-steps of the step.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("chimney.HydroForce.v1")]
#[repr(C)]
pub struct HydroForce {
    /// Force, x (N/m, per unit depth).
    pub fx: f64,
    /// Force, y (N/m, per unit depth).
    pub fy: f64,
    /// Torque about the disk centre, counter-clockwise positive (N·m/m, per unit depth).
    pub torque: f64,
}

/// The header in front of every step message (both directions), also used to stop.
///
/// A step message carries `count` payload elements (one per particle, indexed by particle
/// id). A stop message sets [`StepHeader::STOP`] (and [`StepHeader::ERROR`] for a failure),
/// carries no payload (`count == 0`), and says why in `reason`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("chimney.StepHeader.v3")]
#[repr(C)]
pub struct StepHeader {
    /// Coupling step `n` the payload belongs to (the state at `t_n`, or the force over
    /// `[t_n, t_{n+1}]`).
    pub step: u64,
    /// Physical time `t_n` of that step (s).
    pub time: f64,
    /// Number of payload elements that follow (particles), 0 for a stop.
    pub count: u64,
    /// Bit set of [`StepHeader::STOP`], [`StepHeader::ERROR`], [`StepHeader::CHECKPOINT`],
    /// [`StepHeader::INTERRUPT`].
    pub flags: u64,
    /// Why the sender stops (UTF-8, NUL padded); empty unless [`StepHeader::STOP`] is set.
    pub reason: [u8; REASON_LEN],
}

impl StepHeader {
    /// The sender stops: no further message follows from it.
    pub const STOP: u64 = 1;
    /// The stop is due to a failure (set together with [`StepHeader::STOP`]).
    pub const ERROR: u64 = 2;
    /// On the forces of step `n − 1` (LBM → DEM) only: after the sub-steps of this step,
    /// write the state after `n` steps into the partial checkpoint directory of step `n`
    /// ([`crate::checkpoint::partial_dir`]), then send `ParticleState[n]`. The service
    /// writes its own state after `n` steps meanwhile and completes the checkpoint when
    /// the states arrive (see [`crate::coupling`]). Only sent to an adapter that announced
    /// [`Hello::CAN_CHECKPOINT`].
    pub const CHECKPOINT: u64 = 4;
    /// On states (DEM → LBM) only: SIGINT or SIGTERM reached the adapter. The service ends
    /// the run as it does on its own interrupt (a checkpoint, if the run writes them, then
    /// a stop without [`StepHeader::ERROR`]), so that a signal to the adapter alone, or to
    /// both processes at once, ends the run as an interrupt and not as a failure. The
    /// adapter sets it on every states message after the signal and goes on answering
    /// until that stop.
    pub const INTERRUPT: u64 = 8;

    /// Header of an ordinary step message with `count` payload elements.
    pub fn step(step: u64, time: f64, count: usize) -> Self {
        StepHeader {
            step,
            time,
            count: count as u64,
            flags: 0,
            reason: [0; REASON_LEN],
        }
    }

    /// Header of a stop message; `error` marks a failure.
    pub fn stop(step: u64, time: f64, error: bool, reason: &str) -> Self {
        StepHeader {
            step,
            time,
            count: 0,
            flags: Self::STOP | if error { Self::ERROR } else { 0 },
            reason: encode_text(reason),
        }
    }

    /// Whether this is a stop message.
    pub fn is_stop(&self) -> bool {
        self.flags & Self::STOP != 0
    }

    /// Whether this stop reports a failure.
    pub fn is_error(&self) -> bool {
        self.flags & Self::ERROR != 0
    }

    /// Whether this step message asks for a checkpoint ([`StepHeader::CHECKPOINT`]).
    pub fn is_checkpoint(&self) -> bool {
        self.flags & Self::CHECKPOINT != 0
    }

    /// Whether these states say that the adapter was interrupted ([`StepHeader::INTERRUPT`]).
    pub fn is_interrupt(&self) -> bool {
        self.flags & Self::INTERRUPT != 0
    }

    /// The reason text (lossy UTF-8, NUL padding removed).
    pub fn reason(&self) -> String {
        decode_text(&self.reason)
    }
}

impl Default for StepHeader {
    fn default() -> Self {
        StepHeader::step(0, 0.0, 0)
    }
}

/// First message of a run, sent by the DEM adapter to the LBM service.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("chimney.Hello.v3")]
#[repr(C)]
pub struct Hello {
    /// The adapter's [`PROTOCOL_VERSION`].
    pub protocol_version: u32,
    /// Bit set of what the adapter can do besides stepping: [`Hello::CAN_CHECKPOINT`];
    /// unknown bits must be zero.
    pub capabilities: u32,
    /// Number of particles the adapter loaded; fixed for the run.
    pub particle_count: u64,
    /// [`scene_hash`] of the scene file the adapter loaded.
    pub scene_hash: u64,
    /// [`particles_hash`] of the disks the adapter loaded from the scene's packing file
    /// (the hash of no disks for a scene without one).
    pub particles_hash: u64,
    /// Name of the adapter's contact-detection backend (UTF-8, NUL padded), for the log.
    pub backend: [u8; NAME_LEN],
}

impl Hello {
    /// The adapter writes its state when asked by [`StepHeader::CHECKPOINT`] (it knows
    /// the checkpoint directory of the run).
    pub const CAN_CHECKPOINT: u32 = 1;

    /// A hello for this crate's [`PROTOCOL_VERSION`], without capabilities.
    pub fn new(backend: &str, particle_count: usize, scene_hash: u64, particles_hash: u64) -> Self {
        Hello {
            protocol_version: PROTOCOL_VERSION,
            capabilities: 0,
            particle_count: particle_count as u64,
            scene_hash,
            particles_hash,
            backend: encode_text(backend),
        }
    }

    /// The same hello announcing `capabilities` (bits of [`Hello::CAN_CHECKPOINT`], …).
    pub fn with_capabilities(mut self, capabilities: u32) -> Self {
        self.capabilities = capabilities;
        self
    }

    /// The backend name (lossy UTF-8, NUL padding removed).
    pub fn backend(&self) -> String {
        decode_text(&self.backend)
    }

    /// Whether the adapter announced [`Hello::CAN_CHECKPOINT`].
    pub fn can_checkpoint(&self) -> bool {
        self.capabilities & Self::CAN_CHECKPOINT != 0
    }
}

/// The LBM service's answer to a [`Hello`].
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("chimney.HandshakeReply.v1")]
#[repr(C)]
pub struct HandshakeReply {
    /// 1: accepted, the exchange starts; 0: refused, see `reason`.
    pub accepted: u32,
    /// The service's [`PROTOCOL_VERSION`].
    pub protocol_version: u32,
    /// Why the hello was refused (UTF-8, NUL padded); empty when accepted.
    pub reason: [u8; REASON_LEN],
}

impl HandshakeReply {
    /// An acceptance.
    pub fn accept() -> Self {
        HandshakeReply {
            accepted: 1,
            protocol_version: PROTOCOL_VERSION,
            reason: [0; REASON_LEN],
        }
    }

    /// A refusal saying why.
    pub fn refuse(reason: &str) -> Self {
        HandshakeReply {
            accepted: 0,
            protocol_version: PROTOCOL_VERSION,
            reason: encode_text(reason),
        }
    }

    /// Whether the hello was accepted.
    pub fn is_accepted(&self) -> bool {
        self.accepted == 1
    }

    /// The reason text (lossy UTF-8, NUL padding removed).
    pub fn reason(&self) -> String {
        decode_text(&self.reason)
    }
}

/// Stable 64-bit hash of a scene file's bytes (FNV-1a 64), which both sides compute over
/// the file they loaded and compare in the handshake.
///
/// It is a fingerprint against loading different files, not a cryptographic digest; it is
/// defined by its algorithm (offset basis `0xcbf29ce484222325`, prime `0x100000001b3`), so
/// any other program speaking the protocol can compute it.
pub fn scene_hash(bytes: &[u8]) -> u64 {
    fnv1a(FNV_OFFSET, bytes.iter().copied())
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

/// FNV-1a 64 of `bytes`, continued from `h`.
fn fnv1a(h: u64, bytes: impl IntoIterator<Item = u8>) -> u64 {
    bytes
        .into_iter()
        .fold(h, |h, b| (h ^ u64::from(b)).wrapping_mul(FNV_PRIME))
}

/// [`scene_hash`] of the file at `path` (the scene file as loaded, byte for byte).
pub fn scene_file_hash(path: &std::path::Path) -> std::io::Result<u64> {
    std::fs::read(path).map(|bytes| scene_hash(&bytes))
}

/// Stable 64-bit hash of the particle data a side loaded, which both sides compute and
/// compare in the handshake: FNV-1a 64 (as [`scene_hash`]) over, for each disk in id
/// order, the little-endian bytes of the IEEE 754 bits of its `x`, `y` and radius, 24
/// bytes per disk. Bit-exact and order-sensitive: a disk moved by one ulp, or two disks
/// swapped, change it. Of no disks it is the FNV offset basis.
pub fn particles_hash(disks: impl IntoIterator<Item = [f64; 3]>) -> u64 {
    disks.into_iter().fold(FNV_OFFSET, |h, d| {
        fnv1a(h, d.into_iter().flat_map(|v| v.to_bits().to_le_bytes()))
    })
}

/// Copies `text` into a NUL-padded byte array, cut at a character boundary if too long.
pub fn encode_text<const N: usize>(text: &str) -> [u8; N] {
    let mut out = [0u8; N];
    let mut end = text.len().min(N);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    out[..end].copy_from_slice(&text.as_bytes()[..end]);
    out
}

/// Reads a NUL-padded byte array back as text (invalid UTF-8 replaced, never panics).
pub fn decode_text(bytes: &[u8]) -> String {
    let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    String::from_utf8_lossy(&bytes[..end]).into_owned()
}

// Layout pins: a failure here means the wire format changed; bump the type names' `.vN`
// and `PROTOCOL_VERSION` together with these numbers.
const _: () = assert!(core::mem::size_of::<ParticleState>() == 56);
const _: () = assert!(core::mem::align_of::<ParticleState>() == 8);
const _: () = assert!(core::mem::size_of::<HydroForce>() == 24);
const _: () = assert!(core::mem::align_of::<HydroForce>() == 8);
const _: () = assert!(core::mem::size_of::<StepHeader>() == 32 + REASON_LEN);
const _: () = assert!(core::mem::align_of::<StepHeader>() == 8);
const _: () = assert!(core::mem::size_of::<Hello>() == 32 + NAME_LEN);
const _: () = assert!(core::mem::align_of::<Hello>() == 8);
const _: () = assert!(core::mem::size_of::<HandshakeReply>() == 8 + REASON_LEN);
const _: () = assert!(core::mem::align_of::<HandshakeReply>() == 4);
const _: () = assert!(REASON_LEN.is_multiple_of(8) && NAME_LEN.is_multiple_of(8));

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_names_are_versioned_and_distinct() {
        // SAFETY: `type_name` is only unsafe to implement; calling it has no precondition.
        let names = unsafe {
            [
                ParticleState::type_name(),
                HydroForce::type_name(),
                StepHeader::type_name(),
                Hello::type_name(),
                HandshakeReply::type_name(),
            ]
        };
        for n in names {
            assert!(n.starts_with("chimney."), "{n}");
            let v = n.rsplit('.').next().unwrap_or("");
            assert!(matches!(v, "v1" | "v2" | "v3"), "{n}");
        }
        let mut sorted = names.to_vec();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), names.len());
    }

    #[test]
    fn fnv1a_matches_published_vectors() {
        // Test vectors of the FNV reference (Fowler, Noll, Vo; draft-eastlake-fnv).
        assert_eq!(scene_hash(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(scene_hash(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(scene_hash(b"foobar"), 0x8594_4171_f739_67e8);
    }

    /// The particle hash is FNV-1a over the little-endian bits of x, y, r per disk, so it
    /// sees one ulp and the order of the disks (test vectors of docs/protocol.md).
    #[test]
    fn particles_hash_is_bit_exact_and_order_sensitive() {
        assert_eq!(particles_hash([]), 0xcbf2_9ce4_8422_2325);
        let bytes: Vec<u8> = [0.5f64, 0.25, 1e-3]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        assert_eq!(particles_hash([[0.5, 0.25, 1e-3]]), scene_hash(&bytes));
        let a = [[0.01, 0.02, 0.004], [0.03, 0.02, 0.005]];
        let h = particles_hash(a);
        assert_ne!(h, particles_hash([a[1], a[0]]), "order");
        let moved = [[f64::from_bits(0.01f64.to_bits() + 1), 0.02, 0.004], a[1]];
        assert_ne!(h, particles_hash(moved), "one ulp");
        assert_ne!(h, particles_hash([a[0]]), "count");
        assert_ne!(
            particles_hash([[0.0, 0.0, 1.0]]),
            particles_hash([[-0.0, 0.0, 1.0]])
        );
    }

    #[test]
    fn scene_file_hash_hashes_the_bytes() {
        let path = std::env::temp_dir().join(format!("chimney-hash-{}.toml", std::process::id()));
        std::fs::write(&path, b"foobar").unwrap();
        let h = scene_file_hash(&path);
        let _ = std::fs::remove_file(&path);
        assert_eq!(h.unwrap(), 0x8594_4171_f739_67e8);
        assert!(scene_file_hash(std::path::Path::new("/nonexistent/scene.toml")).is_err());
    }

    #[test]
    fn text_round_trips_and_is_cut_at_char_boundary() {
        let a: [u8; 8] = encode_text("abc");
        assert_eq!(decode_text(&a), "abc");
        // "é" is two bytes; 7 bytes of "aaaaaaé" would split it.
        let b: [u8; 7] = encode_text("aaaaaaé");
        assert_eq!(decode_text(&b), "aaaaaa");
        let full: [u8; 3] = encode_text("abcdef");
        assert_eq!(decode_text(&full), "abc");
        assert_eq!(decode_text(&[0xff, b'x', 0]), "\u{fffd}x");
    }

    proptest::proptest! {
        /// Any text comes back as its longest prefix that fits, cut at a character
        /// boundary; text that fits (and has no NUL) comes back whole.
        #[test]
        fn text_encoding_keeps_a_prefix(text in "\\PC{0,300}") {
            let bytes: [u8; REASON_LEN] = encode_text(&text);
            let back = decode_text(&bytes);
            proptest::prop_assert!(text.starts_with(&back));
            proptest::prop_assert!(back.len() <= REASON_LEN);
            if text.len() <= REASON_LEN && !text.contains('\0') {
                proptest::prop_assert_eq!(back, text);
            } else if !text.contains('\0') {
                proptest::prop_assert!(back.len() + 4 > REASON_LEN);
            }
        }
    }

    #[test]
    fn stop_header_flags() {
        let s = StepHeader::stop(7, 0.5, true, "diverged");
        assert!(s.is_stop() && s.is_error());
        assert_eq!(
            (s.step, s.count, s.reason()),
            (7, 0, "diverged".to_string())
        );
        let h = StepHeader::step(3, 0.1, 10);
        assert!(!h.is_stop() && !h.is_error() && h.reason().is_empty());
        assert!(!h.is_checkpoint() && !h.is_interrupt());
        let c = StepHeader {
            flags: StepHeader::CHECKPOINT,
            ..h
        };
        assert!(c.is_checkpoint() && !c.is_stop() && !c.is_interrupt());
        let i = StepHeader {
            flags: StepHeader::INTERRUPT,
            ..h
        };
        assert!(i.is_interrupt() && !i.is_stop() && !i.is_checkpoint());
        let hello = Hello::new("cell_list", 3, 7, 9);
        assert!(!hello.can_checkpoint());
        assert!(hello
            .with_capabilities(Hello::CAN_CHECKPOINT)
            .can_checkpoint());
        assert!(ParticleState {
            flags: ParticleState::FIXED,
            ..Default::default()
        }
        .is_fixed());
    }
}
