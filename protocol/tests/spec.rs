//! `docs/protocol.md` is the wire specification another program implements the protocol
//! from; this test reads its tables marked *(pinned)* and compares them with the code:
//! every message's fields (offset, size, type), size, alignment and iceoryx2 type name;
//! the constants; the services (names, payloads, headers, directions) and the settings the
//! real services are created with (read back from iceoryx2); the event ids. A change of the
//! wire format that forgets the spec (or the reverse) fails here.

use std::collections::BTreeMap;
use std::mem::{align_of, offset_of, size_of};

use iceoryx2::prelude::*;
use protocol::messages::{
    HandshakeReply, Hello, HydroForce, ParticleState, StepHeader, NAME_LEN, PROTOCOL_VERSION,
    REASON_LEN,
};
use protocol::transport::ipc::{
    service_names, IpcConfig, IpcRole, IpcService, HINT_EVENT, MAX_LOANED_SAMPLES, MESSAGE_EVENT,
    SLICE_ALLOCATION,
};
use protocol::transport::{AdapterRole, RunId, ServiceRole};

fn spec() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/protocol.md");
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The cells of a Markdown table row, trimmed, backticks removed.
fn cells(line: &str) -> Vec<String> {
    let inner = line.trim().trim_start_matches('|').trim_end_matches('|');
    inner
        .split('|')
        .map(|c| c.trim().replace('`', ""))
        .collect()
}

/// The body rows of the first table after the line that starts with `heading`.
fn table_after(doc: &str, heading: &str) -> Vec<Vec<String>> {
    let mut lines = doc.lines().skip_while(|l| !l.starts_with(heading));
    assert!(
        lines.next().is_some(),
        "spec has no line starting {heading:?}"
    );
    lines
        .skip_while(|l| !l.trim_start().starts_with('|'))
        .take_while(|l| l.trim_start().starts_with('|'))
        .skip(2) // header and separator
        .map(cells)
        .collect()
}

fn size_of_field<T, F>(_: fn(&T) -> &F) -> usize {
    size_of::<F>()
}

/// `(offset, size, name, type)` of each field, from the code.
macro_rules! layout {
    ($t:ty { $($f:ident : $ty:expr),* $(,)? }) => {
        vec![$((
            offset_of!($t, $f),
            size_of_field(|s: &$t| &s.$f),
            stringify!($f).to_string(),
            $ty.to_string(),
        )),*]
    };
}

fn type_name<T: ZeroCopySend>() -> String {
    // SAFETY: `type_name` is only unsafe to implement; calling it has no precondition.
    unsafe { <T as ZeroCopySend>::type_name() }.to_string()
}

struct Message {
    name: &'static str,
    type_name: String,
    size: usize,
    align: usize,
    fields: Vec<(usize, usize, String, String)>,
}

fn messages() -> Vec<Message> {
    let reason = format!("[u8; {REASON_LEN}]");
    let name = format!("[u8; {NAME_LEN}]");
    vec![
        Message {
            name: "ParticleState",
            type_name: type_name::<ParticleState>(),
            size: size_of::<ParticleState>(),
            align: align_of::<ParticleState>(),
            fields: layout!(ParticleState {
                x: "f64",
                y: "f64",
                vx: "f64",
                vy: "f64",
                omega: "f64",
                radius: "f64",
                flags: "u64",
            }),
        },
        Message {
            name: "HydroForce",
            type_name: type_name::<HydroForce>(),
            size: size_of::<HydroForce>(),
            align: align_of::<HydroForce>(),
            fields: layout!(HydroForce {
                fx: "f64",
                fy: "f64",
                torque: "f64"
            }),
        },
        Message {
            name: "StepHeader",
            type_name: type_name::<StepHeader>(),
            size: size_of::<StepHeader>(),
            align: align_of::<StepHeader>(),
            fields: layout!(StepHeader {
                step: "u64",
                time: "f64",
                count: "u64",
                flags: "u64",
                reason: reason,
            }),
        },
        Message {
            name: "Hello",
            type_name: type_name::<Hello>(),
            size: size_of::<Hello>(),
            align: align_of::<Hello>(),
            fields: layout!(Hello {
                protocol_version: "u32",
                capabilities: "u32",
                particle_count: "u64",
                scene_hash: "u64",
                particles_hash: "u64",
                backend: name,
            }),
        },
        Message {
            name: "HandshakeReply",
            type_name: type_name::<HandshakeReply>(),
            size: size_of::<HandshakeReply>(),
            align: align_of::<HandshakeReply>(),
            fields: layout!(HandshakeReply {
                accepted: "u32",
                protocol_version: "u32",
                reason: reason,
            }),
        },
    ]
}

#[test]
fn message_layouts_match_the_spec() {
    let doc = spec();
    for m in messages() {
        let heading = format!(
            "### `{}` — type name `{}`, size {}, alignment {}",
            m.name, m.type_name, m.size, m.align
        );
        assert!(
            doc.lines().any(|l| l == heading),
            "docs/protocol.md has no heading {heading:?}: type name, size or alignment of {} \
             differ from the code",
            m.name
        );
        let rows: Vec<_> = table_after(&doc, &heading)
            .into_iter()
            .map(|r| {
                let num = |k: usize| r[k].parse::<usize>().unwrap_or(usize::MAX);
                (num(0), num(1), r[2].clone(), r[3].clone())
            })
            .collect();
        assert_eq!(
            rows, m.fields,
            "fields of {} (offset, size, name, type): spec vs code",
            m.name
        );
        // No implicit padding: the fields tile the struct.
        let end = m.fields.iter().map(|f| f.0 + f.1).max().unwrap_or(0);
        assert_eq!(end, m.size, "{} has trailing padding", m.name);
        let mut at = 0;
        for f in &m.fields {
            assert_eq!(f.0, at, "{}: padding before {}", m.name, f.2);
            at += f.1;
        }
    }
}

#[test]
fn constants_match_the_spec() {
    let doc = spec();
    let rows: BTreeMap<String, (String, String)> = table_after(&doc, "## Constants (pinned)")
        .into_iter()
        .map(|r| (r[0].clone(), (r[1].clone(), r[2].clone())))
        .collect();
    let code: BTreeMap<String, (String, String)> = [
        ("PROTOCOL_VERSION", "u32", PROTOCOL_VERSION.to_string()),
        ("NAME_LEN", "–", NAME_LEN.to_string()),
        ("REASON_LEN", "–", REASON_LEN.to_string()),
        (
            "ParticleState::FIXED",
            "u64",
            ParticleState::FIXED.to_string(),
        ),
        ("StepHeader::STOP", "u64", StepHeader::STOP.to_string()),
        ("StepHeader::ERROR", "u64", StepHeader::ERROR.to_string()),
        (
            "StepHeader::CHECKPOINT",
            "u64",
            StepHeader::CHECKPOINT.to_string(),
        ),
        (
            "StepHeader::INTERRUPT",
            "u64",
            StepHeader::INTERRUPT.to_string(),
        ),
        (
            "Hello::CAN_CHECKPOINT",
            "u32",
            Hello::CAN_CHECKPOINT.to_string(),
        ),
        (
            "accepted",
            "u32",
            HandshakeReply::accept().accepted.to_string(),
        ),
    ]
    .into_iter()
    .map(|(n, t, v)| (n.to_string(), (t.to_string(), v)))
    .collect();
    assert_eq!(rows, code, "constants: spec vs code");
    assert_eq!(HandshakeReply::refuse("x").accepted, 0);
    assert!(doc.contains(&format!(
        "specifies protocol version **{PROTOCOL_VERSION}**"
    )));
}

#[test]
fn services_and_events_match_the_spec() {
    let doc = spec();
    let rows = table_after(&doc, "### Services (pinned)");
    let id = RunId::new("spec").expect("run id");
    let names: Vec<String> = service_names(&id)
        .iter()
        .map(|n| n.trim_start_matches("chimney/spec/").to_string())
        .collect();
    let spec_names: Vec<String> = rows.iter().map(|r| r[0].clone()).collect();
    assert_eq!(
        spec_names, names,
        "service suffixes: spec vs ipc::service_names"
    );
    assert_eq!(service_names(&id)[0], "chimney/spec/hello");

    let slice = |t: String| format!("slice of {t}");
    let header = type_name::<StepHeader>();
    let (a2s, s2a) = ("adapter → service", "service → adapter");
    // (suffix, pattern, payload, user header, direction), from the code.
    let code: Vec<[String; 5]> = [
        (
            ServiceRole::HANDSHAKE_IN,
            "publish–subscribe",
            type_name::<Hello>(),
            "none".into(),
            a2s,
        ),
        (
            ServiceRole::HANDSHAKE_OUT,
            "publish–subscribe",
            type_name::<HandshakeReply>(),
            "none".into(),
            s2a,
        ),
        (
            AdapterRole::DATA_OUT,
            "publish–subscribe",
            slice(type_name::<ParticleState>()),
            header.clone(),
            a2s,
        ),
        (
            ServiceRole::DATA_OUT,
            "publish–subscribe",
            slice(type_name::<HydroForce>()),
            header.clone(),
            s2a,
        ),
        (
            AdapterRole::STOP_OUT,
            "publish–subscribe",
            type_name::<StepHeader>(),
            "none".into(),
            a2s,
        ),
        (
            ServiceRole::STOP_OUT,
            "publish–subscribe",
            type_name::<StepHeader>(),
            "none".into(),
            s2a,
        ),
        (AdapterRole::WAKE_OUT, "event", "–".into(), "–".into(), a2s),
        (ServiceRole::WAKE_OUT, "event", "–".into(), "–".into(), s2a),
    ]
    .into_iter()
    .map(|(n, p, t, h, d)| [n.to_string(), p.to_string(), t, h, d.to_string()])
    .collect();
    let spec_rows: Vec<[String; 5]> = rows
        .iter()
        .map(|r| [0, 1, 2, 3, 4].map(|k| r[k].clone()))
        .collect();
    assert_eq!(spec_rows, code, "services: spec vs code");
    // The adapter's constants mirror the service's.
    assert_eq!(AdapterRole::HANDSHAKE_OUT, ServiceRole::HANDSHAKE_IN);
    assert_eq!(AdapterRole::DATA_IN, ServiceRole::DATA_OUT);
    assert_eq!(AdapterRole::STOP_IN, ServiceRole::STOP_OUT);
    assert_eq!(AdapterRole::WAKE_IN, ServiceRole::WAKE_OUT);

    let events: Vec<(usize, String)> = table_after(&doc, "### Events (pinned)")
        .into_iter()
        .map(|r| (r[0].parse().unwrap_or(usize::MAX), r[1].clone()))
        .collect();
    assert_eq!(
        events,
        vec![
            (MESSAGE_EVENT.as_value(), "MESSAGE_EVENT".to_string()),
            (HINT_EVENT.as_value(), "HINT_EVENT".to_string()),
        ]
    );
}

/// The settings table, `setting → (publish–subscribe, event)`.
fn settings(doc: &str) -> BTreeMap<String, (String, String)> {
    table_after(doc, "Settings (pinned):")
        .into_iter()
        .map(|r| (r[0].clone(), (r[1].clone(), r[2].clone())))
        .collect()
}

/// Opens the service end of a fresh run and reads back, through iceoryx2, the static
/// configuration of every service it created: what a peer's `open` is checked against.
#[test]
fn created_services_have_the_spec_settings() {
    let doc = spec();
    let s = settings(&doc);
    let ps = |k: &str| -> usize {
        s.get(k)
            .unwrap_or_else(|| panic!("no setting {k:?} in the spec"))
            .0
            .parse()
            .unwrap_or_else(|_| panic!("setting {k:?} is not a number"))
    };
    let ev = |k: &str| -> usize {
        s.get(k)
            .unwrap_or_else(|| panic!("no setting {k:?} in the spec"))
            .1
            .parse()
            .unwrap_or_else(|_| panic!("event setting {k:?} is not a number"))
    };
    assert_eq!(ps("publisher max_loaned_samples"), MAX_LOANED_SAMPLES);
    assert_eq!(
        ps("slice publisher initial_max_slice_len"),
        IpcConfig::default().initial_max_slice_len
    );
    assert_eq!(
        s["slice publisher allocation_strategy"].0,
        format!("{SLICE_ALLOCATION:?}")
    );

    let id = RunId::new(&format!("spec-{}", std::process::id())).expect("run id");
    let _end = IpcService::open(&id, &IpcConfig::default()).expect("open the service end");
    let node = NodeBuilder::new()
        .create::<ipc::Service>()
        .expect("a node to look with");
    let [hello, reply, particles, forces, stop_a, stop_s, wake_s, wake_a] = service_names(&id);
    let sn = |n: &str| ServiceName::new(n).expect("service name");

    let check_ps =
        |name: &str, cfg: &iceoryx2::service::static_config::publish_subscribe::StaticConfig| {
            assert_eq!(
                cfg.max_publishers(),
                ps("max_publishers / max_notifiers"),
                "{name}"
            );
            assert_eq!(
                cfg.max_subscribers(),
                ps("max_subscribers / max_listeners"),
                "{name}"
            );
            assert_eq!(cfg.max_nodes(), ps("max_nodes"), "{name}");
            assert_eq!(cfg.history_size(), ps("history_size"), "{name}");
            assert_eq!(
                cfg.subscriber_max_buffer_size(),
                ps("subscriber_max_buffer_size"),
                "{name}"
            );
            assert_eq!(
                cfg.subscriber_max_borrowed_samples(),
                ps("subscriber_max_borrowed_samples"),
                "{name}"
            );
        };
    let check_types = |name: &str,
                       cfg: &iceoryx2::service::static_config::publish_subscribe::StaticConfig,
                       payload: (String, usize, usize),
                       dynamic: bool,
                       header: (String, usize, usize)| {
        let d = cfg.message_type_details();
        let p = &d.payload;
        assert_eq!(
            (p.type_name().to_string(), p.size(), p.alignment()),
            payload,
            "{name} payload"
        );
        assert_eq!(
            matches!(
                p.variant(),
                iceoryx2::service::static_config::message_type_details::TypeVariant::Dynamic
            ),
            dynamic,
            "{name} payload variant"
        );
        let h = &d.user_header;
        assert_eq!(
            (h.type_name().to_string(), h.size(), h.alignment()),
            header,
            "{name} user header"
        );
    };
    fn details<T: ZeroCopySend>() -> (String, usize, usize) {
        (type_name::<T>(), size_of::<T>(), align_of::<T>())
    }
    let none = ("()".to_string(), 0, 1);

    macro_rules! fixed {
        ($name:expr, $t:ty) => {{
            let f = node
                .service_builder(&sn(&$name))
                .publish_subscribe::<$t>()
                .open()
                .unwrap_or_else(|e| panic!("open {}: {e:?}", $name));
            check_ps(&$name, f.static_config());
            check_types(
                &$name,
                f.static_config(),
                details::<$t>(),
                false,
                none.clone(),
            );
        }};
    }
    macro_rules! sliced {
        ($name:expr, $t:ty) => {{
            let f = node
                .service_builder(&sn(&$name))
                .publish_subscribe::<[$t]>()
                .user_header::<StepHeader>()
                .open()
                .unwrap_or_else(|e| panic!("open {}: {e:?}", $name));
            check_ps(&$name, f.static_config());
            check_types(
                &$name,
                f.static_config(),
                details::<$t>(),
                true,
                details::<StepHeader>(),
            );
        }};
    }
    fixed!(hello, Hello);
    fixed!(reply, HandshakeReply);
    sliced!(particles, ParticleState);
    sliced!(forces, HydroForce);
    fixed!(stop_a, StepHeader);
    fixed!(stop_s, StepHeader);
    for name in [wake_s, wake_a] {
        let f = node
            .service_builder(&sn(&name))
            .event()
            .open()
            .unwrap_or_else(|e| panic!("open {name}: {e:?}"));
        let cfg = f.static_config();
        assert_eq!(
            cfg.max_notifiers(),
            ev("max_publishers / max_notifiers"),
            "{name}"
        );
        assert_eq!(
            cfg.max_listeners(),
            ev("max_subscribers / max_listeners"),
            "{name}"
        );
        assert_eq!(cfg.max_nodes(), ev("max_nodes"), "{name}");
    }
}

#[test]
fn scene_hash_test_vectors_of_the_spec() {
    let doc = spec();
    for (text, hex) in [
        ("", "cbf29ce484222325"),
        ("a", "af63dc4c8601ec8c"),
        ("foobar", "85944171f73967e8"),
    ] {
        assert!(
            doc.contains(&format!("`\"{text}\"` → `{hex}`")),
            "the spec lost the test vector of {text:?}"
        );
        assert_eq!(
            format!("{:016x}", protocol::messages::scene_hash(text.as_bytes())),
            hex
        );
    }
}

#[test]
fn particles_hash_test_vectors_of_the_spec() {
    let doc = spec();
    let vectors: [(&str, &[[f64; 3]], &str); 3] = [
        ("none", &[], "cbf29ce484222325"),
        (
            "`[0.5, 0.25, 0.001]`",
            &[[0.5, 0.25, 0.001]],
            "aacc0e6b727411df",
        ),
        (
            "`[0.01, 0.02, 0.004], [0.03, 0.02, 0.005]`",
            &[[0.01, 0.02, 0.004], [0.03, 0.02, 0.005]],
            "1f671cf77fe73a0b",
        ),
    ];
    for (text, disks, hex) in vectors {
        assert!(
            doc.contains(&format!("{text} → `{hex}`")),
            "the spec lost the particle hash test vector of {text}"
        );
        assert_eq!(
            format!(
                "{:016x}",
                protocol::messages::particles_hash(disks.iter().copied())
            ),
            hex
        );
    }
}
