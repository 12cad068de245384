//! Every parser of outside input, fed generated text and bytes and real samples with random
//! damage through the harnesses of `pitwall::fuzzing` (the cargo-fuzz targets' own): each
//! returns a value or an error, never a panic. The Udacity wire format also round trips. (Files
//! that pitwall writes are read back in the other tests; here are the inputs it does not
//! control: the simulator's and servers' messages, hand-edited tracks, keymaps, studies,
//! journals and session files, Udacity-era logs, foreign model files, corrupt JPEGs.)

mod common;

use std::sync::Arc;

use std::sync::OnceLock;

use pitwall::fuzzing::{self, SessionFile};
use pitwall::link::udacity::wire::{self, Packet, Telemetry};
use pitwall::model::file::{Model, ModelMeta};
use pitwall::model::pilotnet::PilotNet;
use proptest::prelude::*;

const SPEEDWAY: &str = include_str!("../src/sim/track/builtin/speedway.toml");
const DEFAULT_KEYMAP: &str = include_str!("../keymaps/default.toml");
const TELEMETRY: &str = r#"42["telemetry",{"steering_angle":"-1.2500","throttle":"0.2000","speed":"9.8765","image":"/9j/4AAQSkZJRgABAQAAAQABAAD/2wBDAAgGBgcG"}]"#;
const STUDY: &str = include_str!("../studies/table3.toml");
const LOG_LINE: &str = "IMG/center_2016_12_01_13_30_48_287.jpg, IMG/left_2016_12_01_13_30_48_287.jpg, IMG/right_2016_12_01_13_30_48_287.jpg, 0, 0, 0, 22.14829";

/// `text` with up to `edits` random changes: a character replaced, inserted or deleted, or a
/// stretch cut out.
fn damaged(text: &'static str) -> impl Strategy<Value = String> {
    let len = text.chars().count().max(1);
    proptest::collection::vec((0..4u8, 0..len, any::<char>(), 0..len), 1..8).prop_map(
        move |edits| {
            let mut chars: Vec<char> = text.chars().collect();
            for (kind, at, c, span) in edits {
                let at = at.min(chars.len());
                match kind {
                    0 if at < chars.len() => chars[at] = c,
                    1 => chars.insert(at, c),
                    2 if at < chars.len() => {
                        chars.remove(at);
                    }
                    _ => {
                        let end = (at + span % 40).min(chars.len());
                        chars.drain(at..end);
                    }
                }
            }
            chars.into_iter().collect()
        },
    )
}

/// `bytes` with up to five bytes replaced, cut short at a random place half the time.
fn damaged_bytes(bytes: &'static [u8]) -> impl Strategy<Value = Vec<u8>> {
    let len = bytes.len().max(1);
    (proptest::collection::vec((0..len, any::<u8>()), 1..6), any::<bool>(), 0..len).prop_map(
        move |(flips, cut, at)| {
            let mut damaged = bytes.to_vec();
            for (i, byte) in flips {
                if let Some(b) = damaged.get_mut(i) {
                    *b = byte;
                }
            }
            if cut {
                damaged.truncate(at);
            }
            damaged
        },
    )
}

/// Digits, signs, separators and JSON punctuation: text that gets past the first checks.
fn jsonish() -> impl Strategy<Value = String> {
    proptest::string::string_regex(r#"[0-9\[\]{}",:.eE+\- a-z"]{0,80}"#).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn the_udacity_wire_parser_never_panics(text in any::<String>(), near in damaged(TELEMETRY), tail in jsonish()) {
        fuzzing::udacity_packet(text.as_bytes());
        fuzzing::udacity_packet(near.as_bytes());
        for prefix in ["0", "2", "3", "40", "41", "42", "42[\"telemetry\",", "42[\"steer\","] {
            fuzzing::udacity_packet(format!("{prefix}{tail}").as_bytes());
        }
    }

    #[test]
    fn telemetry_round_trips_through_the_wire_format(
        steering in -25.0f64..25.0,
        throttle in 0.0f64..1.0,
        speed in 0.0f64..200.0,
        image in proptest::collection::vec(any::<u8>(), 0..64),
    ) {
        let mut jpeg = vec![0xFF, 0xD8];
        jpeg.extend(image);
        let sent = Telemetry { steering_deg: steering, throttle, speed_mph: speed, jpeg: Arc::from(jpeg) };
        let Ok(Packet::Telemetry(got)) = wire::parse(&wire::telemetry(&sent)) else {
            panic!("telemetry did not parse back");
        };
        prop_assert_eq!(&got.jpeg, &sent.jpeg);
        // Four decimals on the wire, as the Unity client writes them.
        prop_assert!((got.steering_deg - steering).abs() <= 5e-5);
        prop_assert!((got.throttle - throttle).abs() <= 5e-5);
        prop_assert!((got.speed_mph - speed).abs() <= 5e-5);
    }

    #[test]
    fn driving_log_lines_never_panic(text in any::<String>(), near in damaged(LOG_LINE)) {
        let _ = pitwall::recording::udacity_log::parse_line(&text);
        let _ = pitwall::recording::udacity_log::parse_line(&near);
    }

    #[test]
    fn track_files_never_panic(near in damaged(SPEEDWAY), text in any::<String>()) {
        fuzzing::track_file(near.as_bytes());
        fuzzing::track_file(text.as_bytes());
    }

    #[test]
    fn study_files_never_panic(text in any::<String>(), near in damaged(STUDY)) {
        fuzzing::study_file(text.as_bytes());
        fuzzing::study_file(near.as_bytes());
    }
}

/// A gym-donkeycar client's side of a conversation: messages back to back, numbers as strings.
const DONKEY_CLIENT: &str = concat!(
    r#"{"msg_type": "get_scene_names"}{"msg_type": "load_scene", "scene_name": "lake"}"#,
    r#"{"msg_type": "car_config", "body_style": "donkey", "body_r": "255", "car_name": "x"}"#,
    r#"{"msg_type": "control", "steering": "0.25", "throttle": "0.3", "brake": "0.0"}"#,
    r#"{"msg_type": "control", "steering": "-1.5", "throttle": "-0.2", "brake": "0.0"}"#,
    r#"{"msg_type": "reset_car"}{"msg_type": "control", "steering": "0,1", "throttle": "1"}"#,
    r#"{"msg_type": "exit_scene"}"#,
);

/// Every input a fuzz target ever crashed on, kept under `tests/fixtures/fuzz/TARGET/`, goes
/// through its harness again; a track point 4.4e21 m out once made the centerline's sample
/// count overflow its allocation.
#[test]
fn inputs_that_once_crashed_a_fuzz_target_no_longer_do() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz");
    let mut cases = 0;
    for target in std::fs::read_dir(&root).unwrap().flatten() {
        let name = target.file_name().to_string_lossy().into_owned();
        for case in std::fs::read_dir(target.path()).unwrap().flatten() {
            let data = std::fs::read(case.path()).unwrap();
            match name.as_str() {
                "track_file" => {
                    let err = pitwall::sim::track::Track::from_toml(
                        &String::from_utf8_lossy(&data),
                        "case.toml",
                    )
                    .unwrap_err();
                    assert!(err.to_string().contains("points"), "{err}");
                }
                other => panic!("no harness for fuzz target {other}"),
            }
            cases += 1;
        }
    }
    assert!(cases > 0, "no regression cases under {}", root.display());
}

/// The Donkey simulator's side: newline-terminated, a telemetry with comma decimals.
const DONKEY_SIM: &str = concat!(
    "{\"msg_type\":\"scene_selection_ready\",\"loaded\":\"1\"}\n",
    "{\"msg_type\":\"scene_names\",\"scene_names\":[\"generated_road\",\"warehouse\"]}\n",
    "{\"msg_type\":\"car_loaded\"}\n",
    "{\"msg_type\":\"telemetry\",\"steering_angle\":-0,25,\"throttle\":0,3,\"speed\":1,5,",
    "\"image\":\"/9j/4AAQSkZJRg==\",\"hit\":\"none\",\"cte\":0,125}\n",
    "{\"msg_type\":\"cross_start\",\"lap_time\":12.5}\n",
);

#[test]
fn both_donkey_harnesses_play_a_whole_conversation() {
    assert_eq!(
        fuzzing::donkey_client(DONKEY_SIM.as_bytes()),
        "the Donkey sim closed the connection"
    );
    assert_eq!(
        fuzzing::donkey_server(DONKEY_CLIENT.as_bytes()),
        "the client closed the connection"
    );
    let ended = fuzzing::donkey_server(b"{\"msg_type\": \"get_scene_names\"} [1, 2]");
    assert!(ended.contains("not an object"), "{ended}");
}

proptest! {
    // The websocket harnesses simulate and render a frame per packet; the file harnesses write
    // a file per case.
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn the_udacity_server_takes_any_bytes_from_a_simulator(near in damaged_bytes(&samples().sim_side), raw in proptest::collection::vec(any::<u8>(), 0..256)) {
        let _ = fuzzing::udacity_server(&near);
        let _ = fuzzing::udacity_server(&raw);
    }

    #[test]
    fn the_udacity_client_takes_any_bytes_from_a_server(near in damaged_bytes(&samples().server_side), raw in proptest::collection::vec(any::<u8>(), 0..256)) {
        let _ = fuzzing::udacity_client(&near);
        let _ = fuzzing::udacity_client(&raw);
    }

    #[test]
    fn session_files_never_stop_a_session_from_opening(
        log in damaged(&samples().driving_log),
        frames in damaged(&samples().frames),
        info in damaged(&samples().info),
    ) {
        let dir = tempfile::tempdir().unwrap();
        fuzzing::session_file(&dir.path().join("log"), SessionFile::DrivingLog, log.as_bytes());
        fuzzing::session_file(&dir.path().join("frames"), SessionFile::Frames, frames.as_bytes());
        fuzzing::session_file(&dir.path().join("info"), SessionFile::Info, info.as_bytes());
    }

    #[test]
    fn hand_edited_journals_never_stop_a_session_from_opening(lines in proptest::collection::vec(damaged(r#"{"rev":1,"at":"2026-12-13T10:00:00.000Z","edit":{"op":"delete","range":{"start":5,"end":10}}}"#), 1..6)) {
        let dir = tempfile::tempdir().unwrap();
        let session = dir.path().join("s");
        common::write_session(&session, 20);
        std::fs::write(session.join("edits.jsonl"), lines.join("\n")).unwrap();
        let _ = pitwall::recording::Session::open(&session);
        fuzzing::session_file(&dir.path().join("t"), SessionFile::Edits, lines.join("\n").as_bytes());
    }

    #[test]
    fn the_donkey_server_takes_any_bytes_from_a_client(near in damaged_bytes(DONKEY_CLIENT.as_bytes()), raw in proptest::collection::vec(any::<u8>(), 0..256)) {
        let ended = fuzzing::donkey_server(&near);
        prop_assert!(!ended.is_empty());
        let _ = fuzzing::donkey_server(&raw);
    }

    #[test]
    fn the_donkey_client_takes_any_bytes_from_a_simulator(near in damaged_bytes(DONKEY_SIM.as_bytes()), raw in proptest::collection::vec(any::<u8>(), 0..256)) {
        prop_assert!(!fuzzing::donkey_client(&near).is_empty());
        let _ = fuzzing::donkey_client(&raw);
    }

    #[test]
    fn donkeycar_tub_files_never_stop_a_tub_from_opening(
        manifest in damaged(fuzzing::TUB_MANIFEST),
        catalog in damaged(fuzzing::TUB_CATALOG),
    ) {
        let dir = tempfile::tempdir().unwrap();
        fuzzing::tub_file(&dir.path().join("m"), fuzzing::TubFile::Manifest, manifest.as_bytes());
        fuzzing::tub_file(&dir.path().join("c"), fuzzing::TubFile::Catalog, catalog.as_bytes());
    }

    #[test]
    fn keymap_files_never_panic(near in damaged(DEFAULT_KEYMAP)) {
        let dir = tempfile::tempdir().unwrap();
        fuzzing::keymap_file(dir.path(), near.as_bytes());
    }

    #[test]
    fn model_files_never_panic(flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6), cut in any::<prop::sample::Index>()) {
        let bytes = &samples().model;
        let mut damaged = bytes.clone();
        // The header (a length and JSON) is where a foreign or damaged file differs first.
        let header = 8 + u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        for (at, byte) in flips {
            damaged[at.index(header)] = byte;
        }
        let dir = tempfile::tempdir().unwrap();
        fuzzing::model_file(dir.path(), &damaged);
        fuzzing::model_file(dir.path(), &damaged[..cut.index(damaged.len())]);
    }

    #[test]
    fn corrupt_and_truncated_jpegs_never_panic(near in damaged_bytes(&samples().jpeg)) {
        fuzzing::camera_jpeg(&near);
    }
}

/// Real samples of what outside programs send and users hand over, made once per test binary.
struct Samples {
    /// A session's files as the recorder writes them.
    driving_log: String,
    frames: String,
    info: String,
    /// A saved (untrained) model.
    model: Vec<u8>,
    /// A camera frame.
    jpeg: Vec<u8>,
    /// The Unity sim's side of a conversation: telemetry in 1016-byte masked frames, a ping,
    /// null telemetry and a close.
    sim_side: Vec<u8>,
    /// A drive.py server's side: open, connect, ping, steers and a close.
    server_side: Vec<u8>,
}

fn samples() -> &'static Samples {
    static SAMPLES: OnceLock<Samples> = OnceLock::new();
    SAMPLES.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let session = dir.path().join("s");
        common::write_session(&session, 6);
        let text = |name: &str| std::fs::read_to_string(session.join(name)).unwrap();
        let path = dir.path().join("m.safetensors");
        let (varmap, _) = PilotNet::seeded(1).unwrap();
        Model::from_varmap(&varmap, ModelMeta::untrained()).unwrap().save(&path).unwrap();
        let jpeg = common::jpeg(1);
        let telemetry = wire::telemetry(&Telemetry {
            steering_deg: -1.25,
            throttle: 0.2,
            speed_mph: 9.87,
            jpeg: jpeg.clone(),
        });
        let mask = Some([0x12, 0x34, 0x56, 0x78]);
        let mut sim_side = fragmented(&telemetry, mask);
        sim_side.extend(ws_frame(b"2", 1, true, mask));
        sim_side.extend(ws_frame(br#"42["telemetry",null]"#, 1, true, mask));
        sim_side.extend(ws_frame(&1000u16.to_be_bytes(), 8, true, mask));
        let mut server_side = Vec::new();
        for packet in [
            r#"0{"sid":"0123456789abcdef","upgrades":[],"pingInterval":25000,"pingTimeout":60000}"#,
            "40",
            "2",
            r#"42["steer",{"steering_angle":"0.1000","throttle":"0.3000"}]"#,
            r#"42["steer",{"steering_angle":0.1,"throttle":0.3}]"#,
            r#"42["manual",{}]"#,
        ] {
            server_side.extend(ws_frame(packet.as_bytes(), 1, true, None));
        }
        server_side.extend(ws_frame(&1000u16.to_be_bytes(), 8, true, None));
        Samples {
            driving_log: text("driving_log.csv"),
            frames: text("frames.csv"),
            info: text("session.toml"),
            model: std::fs::read(&path).unwrap(),
            jpeg: jpeg.to_vec(),
            sim_side,
            server_side,
        }
    })
}

/// A text message in 1016-byte frames, as the Unity sim's websocket-sharp writes it.
fn fragmented(text: &str, mask: Option<[u8; 4]>) -> Vec<u8> {
    let parts: Vec<&[u8]> = text.as_bytes().chunks(1016).collect();
    let mut out = Vec::new();
    for (i, part) in parts.iter().enumerate() {
        out.extend(ws_frame(part, u8::from(i == 0), i + 1 == parts.len(), mask));
    }
    out
}

/// One websocket frame (RFC 6455): a client's frames are masked, a server's are not.
fn ws_frame(payload: &[u8], opcode: u8, fin: bool, mask: Option<[u8; 4]>) -> Vec<u8> {
    let mut out = vec![if fin { 0x80 } else { 0 } | opcode];
    let masked = if mask.is_some() { 0x80 } else { 0 };
    match payload.len() {
        // Lengths up to 125 fit the first byte; 126 and 127 say a 16- or 64-bit length follows.
        n if n < 0x7e => out.push(masked | n as u8),
        n if n < 65536 => {
            out.push(masked | 0x7e);
            out.extend((n as u16).to_be_bytes());
        }
        n => {
            out.push(masked | 0x7f);
            out.extend((n as u64).to_be_bytes());
        }
    }
    match mask {
        Some(key) => {
            out.extend(key);
            out.extend(payload.iter().enumerate().map(|(i, b)| b ^ key[i % 4]));
        }
        None => out.extend(payload),
    }
    out
}

#[test]
fn the_server_harness_reaches_the_end_of_a_unity_conversation() {
    // The close frame comes last: a harness stopped early by its stream would end otherwise.
    assert_eq!(fuzzing::udacity_server(&samples().sim_side), "closed by the simulator");
}

#[test]
fn the_client_harness_reaches_the_end_of_a_server_conversation() {
    assert_eq!(fuzzing::udacity_client(&samples().server_side), "closed by the server");
}
