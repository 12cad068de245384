//! Every parser of outside input, fed generated text and bytes and real samples with random
//! damage: each returns a value or an error, never a panic. The Udacity wire format also round
//! trips. (Files that pitwall writes are read back in the other tests; here are the inputs it
//! does not control: the simulator's messages, hand-edited tracks, keymaps, studies and
//! journals, Udacity-era logs, foreign model files.)

mod common;

use std::sync::Arc;

use pitwall::input::{Keymap, KeymapChoice};
use pitwall::link::udacity::wire::{self, Packet, Telemetry};
use pitwall::model::file::{Model, ModelMeta, read_meta};
use pitwall::model::pilotnet::PilotNet;
use pitwall::recording::udacity_log::parse_line;
use pitwall::sim::track::Track;
use pitwall::study::spec::Study;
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

/// Digits, signs, separators and JSON punctuation: text that gets past the first checks.
fn jsonish() -> impl Strategy<Value = String> {
    proptest::string::string_regex(r#"[0-9\[\]{}",:.eE+\- a-z"]{0,80}"#).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn the_udacity_wire_parser_never_panics(text in any::<String>(), near in damaged(TELEMETRY), tail in jsonish()) {
        let _ = wire::parse(&text);
        let _ = wire::parse(&near);
        for prefix in ["0", "2", "3", "40", "41", "42", "42[\"telemetry\",", "42[\"steer\","] {
            let _ = wire::parse(&format!("{prefix}{tail}"));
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
        let _ = parse_line(&text);
        let _ = parse_line(&near);
    }

    #[test]
    fn track_files_never_panic(near in damaged(SPEEDWAY), text in any::<String>()) {
        let _ = Track::from_toml(&near, "fuzzed.toml");
        let _ = Track::from_toml(&text, "fuzzed.toml");
    }

    #[test]
    fn study_files_never_panic(text in any::<String>(), near in damaged(STUDY)) {
        let _ = Study::parse(&text, "fuzzed.toml");
        let _ = Study::parse(&near, "fuzzed.toml");
    }
}

proptest! {
    // These write a file per case.
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn keymap_files_never_panic(near in damaged(DEFAULT_KEYMAP)) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("keymap.toml");
        std::fs::write(&path, near).unwrap();
        let choice = KeymapChoice { keymap: Some(path.display().to_string()), user_file: None };
        let _ = Keymap::resolve(&choice);
    }

    #[test]
    fn model_files_never_panic(flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6), cut in any::<prop::sample::Index>()) {
        let bytes = seeded_model_bytes();
        let path = std::path::Path::new("fuzzed.safetensors");
        let mut damaged = bytes.to_vec();
        // The header (a length and JSON) is where a foreign or damaged file differs first.
        let header = 8 + u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        for (at, byte) in flips {
            damaged[at.index(header)] = byte;
        }
        let _ = read_meta(path, &damaged);
        let _ = read_meta(path, &damaged[..cut.index(damaged.len())]);
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("m.safetensors");
        std::fs::write(&file, &damaged).unwrap();
        let _ = Model::load(&file);
    }

    #[test]
    fn hand_edited_journals_never_stop_a_session_from_opening(lines in proptest::collection::vec(damaged(r#"{"rev":1,"at":"2026-12-13T10:00:00.000Z","edit":{"op":"delete","range":{"start":5,"end":10}}}"#), 1..6)) {
        let dir = tempfile::tempdir().unwrap();
        let session = dir.path().join("s");
        common::write_session(&session, 20);
        std::fs::write(session.join("edits.jsonl"), lines.join("\n")).unwrap();
        let _ = pitwall::recording::Session::open(&session);
    }
}

fn seeded_model_bytes() -> &'static [u8] {
    static BYTES: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    BYTES.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.safetensors");
        let (varmap, _) = PilotNet::seeded(1).unwrap();
        Model::from_varmap(&varmap, ModelMeta::untrained()).unwrap().save(&path).unwrap();
        std::fs::read(&path).unwrap()
    })
}
