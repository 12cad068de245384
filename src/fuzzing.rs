//! One harness per parser of outside input: each takes whatever bytes a file, a socket or a
//! user might hand pitwall and must return, never panic. The cargo-fuzz targets under `fuzz/`
//! call these (coverage-guided, by hand or in a nightly job) and `tests/parsers_never_panic.rs`
//! calls the same functions with generated and damaged samples in every test run, so an input
//! a fuzzer finds is replayed by the same code the tests run.
//!
//! Files are read through their real entry points (a session opens with [`Session::open`], a
//! keymap resolves through [`Keymap::resolve`]), so the harnesses that need a file take a
//! scratch folder to write it in.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, OnceLock};

use crate::input::{Keymap, KeymapChoice};
use crate::link::udacity::client::drive_stream;
use crate::link::udacity::server::serve_stream;
use crate::link::udacity::{ServerConfig, wire};
use crate::model::file::{Model, read_meta};
use crate::model::preprocess::{PreprocessSpec, Preprocessor};
use crate::recording::schema::{
    FrameRecord, LogRow, SessionDriver, SessionInfo, frame_line, frames_header,
};
use crate::recording::stats::SessionStats;
use crate::recording::view::EffectiveView;
use crate::recording::{DRIVING_LOG, EDITS, Edit, FRAMES, FrameRange, SESSION, Session, tub};
use crate::sim::Controls;
use crate::sim::simulator::SimConfig;
use crate::sim::track::Track;
use crate::study::spec::Study;

/// One Engine.IO or Socket.IO packet as the Unity simulator or a `drive.py` server sends it.
pub fn udacity_packet(data: &[u8]) {
    let _ = wire::parse(&String::from_utf8_lossy(data));
}

/// A simulator's side of a connection to `pitwall serve`: the HTTP upgrade and then frames.
/// Input that does not start with `GET ` gets a valid upgrade request put before it, so the
/// fuzzer spends its time on the frames and packets rather than on guessing the request line.
/// Returns why the server ended the connection.
pub fn udacity_server(data: &[u8]) -> String {
    let mut input = Vec::with_capacity(data.len() + UPGRADE.len());
    if !data.starts_with(b"GET ") {
        input.extend_from_slice(UPGRADE);
    }
    input.extend_from_slice(data);
    let responder = Box::new(|_: &wire::Telemetry| Controls::default());
    // A simulator waits for the upgrade's answer before it sends a frame.
    let request_end = input.windows(4).position(|w| w == b"\r\n\r\n").map_or(0, |i| i + 4);
    let stream = ScriptedStream { input: &input, pause_at: request_end, at: 0 };
    serve_stream(stream, ServerConfig::default(), responder)
}

/// A server's side of a connection from `pitwall sim connect`, after the upgrade: frames that
/// carry packets, each of which may make the client simulate and send a frame. Returns why the
/// client ended the conversation.
pub fn udacity_client(data: &[u8]) -> String {
    let stream = ScriptedStream { input: data, pause_at: 0, at: 0 };
    drive_stream(stream, harness_track(), SimConfig::default())
}

/// The Donkey simulator's side of a conversation with a client that sends `data` (read in
/// pieces), in lockstep, so each `control` after a `load_scene` makes a frame; returns why the
/// conversation ended.
pub fn donkey_server(data: &[u8]) -> String {
    use crate::link::donkey::server::{DonkeyServerConfig, Pacing, converse};
    let stream = ScriptedStream { input: data, pause_at: 0, at: 0 };
    let sim = SimConfig { frame_hz: 20, ..SimConfig::default() };
    let config = DonkeyServerConfig { sim, pacing: Pacing::Lockstep };
    converse(stream, config, &std::sync::atomic::AtomicBool::new(false), "fuzz", &|_| {}).0
}

/// pitwall's Donkey-simulator client (the drive screen's link) reading `data` from a
/// simulator, in pieces; returns why the conversation ended.
pub fn donkey_client(data: &[u8]) -> String {
    use crate::link::donkey::client::converse;
    use crate::link::external::Responder;
    let stream = ScriptedStream { input: data, pause_at: 0, at: 0 };
    let Ok(responder) = Responder::spawn(30.0, 25.0, std::time::Instant::now(), Box::new(drop))
    else {
        return "no model-loader thread".into();
    };
    let (reset, stop) = (AtomicBool::new(true), AtomicBool::default());
    converse(stream, None, &responder, &reset, &stop)
}

/// The session files a harness can replace.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SessionFile {
    /// `driving_log.csv`, in every Udacity variant.
    DrivingLog,
    /// `frames.csv`, pitwall's per-frame sidecar.
    Frames,
    /// `session.toml`.
    Info,
    /// `edits.jsonl`, the edit journal.
    Edits,
}

impl SessionFile {
    fn name(self) -> &'static str {
        match self {
            Self::DrivingLog => DRIVING_LOG,
            Self::Frames => FRAMES,
            Self::Info => SESSION,
            Self::Edits => EDITS,
        }
    }
}

/// A small session in `dir` whose `file` holds `data`; it is opened, its edits applied and its
/// statistics taken, as `pitwall info` does.
pub fn session_file(dir: &Path, file: SessionFile, data: &[u8]) {
    if std::fs::create_dir_all(dir).is_err() {
        return;
    }
    for other in
        [SessionFile::DrivingLog, SessionFile::Frames, SessionFile::Info, SessionFile::Edits]
    {
        let text: &[u8] = if other == file { data } else { template(other).as_bytes() };
        if std::fs::write(dir.join(other.name()), text).is_err() {
            return;
        }
    }
    if let Ok(session) = Session::open(dir) {
        let view = EffectiveView::of(&session);
        let _ = view.kept().count();
        let _ = SessionStats::of(&session);
    }
}

/// The donkeycar tub files a harness can replace.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TubFile {
    /// `manifest.json`.
    Manifest,
    /// `catalog_0.catalog`, the records.
    Catalog,
}

/// A tub manifest as donkeycar 5 writes it: one catalog of three records, one deleted.
pub const TUB_MANIFEST: &str = concat!(
    "[\"cam/image_array\", \"user/angle\", \"user/throttle\", \"user/mode\"]\n",
    "[\"image_array\", \"float\", \"float\", \"str\"]\n{}\n",
    "{\"created_at\": 1797926804.4, \"sessions\": {\"last_id\": 0}}\n",
    "{\"paths\": [\"catalog_0.catalog\"], \"current_index\": 3, \"max_len\": 1000, ",
    "\"deleted_indexes\": [1]}\n",
);
/// The catalog of [`TUB_MANIFEST`].
pub const TUB_CATALOG: &str = concat!(
    "{\"_index\": 0, \"_timestamp_ms\": 1797926804412, \"cam/image_array\": ",
    "\"0_cam_image_array_.jpg\", \"user/angle\": 0.25, \"user/mode\": \"user\", ",
    "\"user/throttle\": 0.3}\n",
    "{\"_index\": 1, \"_timestamp_ms\": 1797926804462, \"user/angle\": -0.5, ",
    "\"user/mode\": \"local_angle\", \"pilot/angle\": 0.1, \"user/throttle\": 0.3}\n",
    "{\"_index\": 2, \"_timestamp_ms\": 1797926804512, \"user/angle\": 1.0}\n",
);

/// A small donkeycar tub in `dir` whose `file` holds `data`; it is opened, its edits applied,
/// its statistics taken, and a delete written back into its manifest, as review does.
pub fn tub_file(dir: &Path, file: TubFile, data: &[u8]) {
    if std::fs::create_dir_all(dir).is_err() {
        return;
    }
    let (manifest, catalog): (&[u8], &[u8]) = match file {
        TubFile::Manifest => (data, TUB_CATALOG.as_bytes()),
        TubFile::Catalog => (TUB_MANIFEST.as_bytes(), data),
    };
    let _ = std::fs::remove_file(dir.join(EDITS));
    if std::fs::write(dir.join(tub::MANIFEST), manifest).is_err()
        || std::fs::write(dir.join("catalog_0.catalog"), catalog).is_err()
    {
        return;
    }
    if let Ok(mut session) = Session::open(dir) {
        let _ = EffectiveView::of(&session).kept().count();
        let _ = SessionStats::of(&session);
        if !session.frames.is_empty() {
            let _ = session.edit(Edit::Delete { range: FrameRange::new(0, 1) });
        }
    }
}

/// A track file.
pub fn track_file(data: &[u8]) {
    let _ = Track::from_toml(&String::from_utf8_lossy(data), "fuzzed.toml");
}

/// A study file.
pub fn study_file(data: &[u8]) {
    let _ = Study::parse(&String::from_utf8_lossy(data), "fuzzed.toml");
}

/// A keymap file, written to `dir` and resolved over the default keymap as `--keymap` does.
pub fn keymap_file(dir: &Path, data: &[u8]) {
    let path = dir.join("keymap.toml");
    if std::fs::create_dir_all(dir).is_err() || std::fs::write(&path, data).is_err() {
        return;
    }
    let choice = KeymapChoice { keymap: Some(path.display().to_string()), user_file: None };
    let _ = Keymap::resolve(&choice);
}

/// A model file: the safetensors header and pitwall's metadata, then every tensor as
/// [`Model::load`] checks it.
pub fn model_file(dir: &Path, data: &[u8]) {
    let _ = read_meta(Path::new("fuzzed.safetensors"), data);
    let path = dir.join("model.safetensors");
    if std::fs::create_dir_all(dir).is_ok() && std::fs::write(&path, data).is_ok() {
        let _ = Model::load(&path);
    }
}

/// A camera frame's JPEG, through the model's decoder (training and driving) and the image
/// decoder of review and the Unity link.
pub fn camera_jpeg(data: &[u8]) {
    let _ = Preprocessor::new(PreprocessSpec::default()).jpeg(data);
    let _ = image::load_from_memory_with_format(data, image::ImageFormat::Jpeg);
}

/// A folder of this process's own under the system's temporary folder, for the harnesses that
/// write a file (the fuzz targets; the tests give each case a folder of its own).
pub fn scratch_dir() -> PathBuf {
    std::env::temp_dir().join(format!("pitwall-fuzz-{}", std::process::id()))
}

/// The request the Unity simulator's websocket-sharp client sends.
const UPGRADE: &[u8] = b"GET /socket.io/?EIO=4&transport=websocket HTTP/1.1\r\n\
Host: 127.0.0.1:4567\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";

/// The files of the session around the one being fuzzed: three frames of a built-in session.
fn template(file: SessionFile) -> &'static str {
    static TEXTS: OnceLock<[String; 4]> = OnceLock::new();
    let texts = TEXTS.get_or_init(|| {
        let rows: String = (0..3)
            .map(|i| {
                LogRow {
                    center: format!("IMG/center_{i}.jpg"),
                    left: format!("IMG/left_{i}.jpg"),
                    right: format!("IMG/right_{i}.jpg"),
                    steering: 0.1 * f64::from(i),
                    throttle: 0.5,
                    brake: 0.0,
                    speed: 20.0,
                }
                .to_line()
            })
            .collect();
        let mut frames = frames_header();
        for i in 0..3u32 {
            frames += &frame_line(
                &FrameRecord {
                    frame: u64::from(i),
                    t: 0.1 * f64::from(i),
                    steering: 0.1 * f64::from(i),
                    throttle: 0.5,
                    speed_mph: 20.0,
                    ..Default::default()
                },
            );
        }
        let info = SessionInfo::builtin("speedway", 10.0, SessionDriver::Human).started_at(0);
        let edit = r#"{"rev":1,"at":"2026-12-13T10:00:00.000Z","edit":{"op":"delete","range":{"start":1,"end":2}}}"#;
        [rows, frames, toml::to_string(&info).unwrap_or_default(), format!("{edit}\n")]
    });
    match file {
        SessionFile::DrivingLog => &texts[0],
        SessionFile::Frames => &texts[1],
        SessionFile::Info => &texts[2],
        SessionFile::Edits => &texts[3],
    }
}

fn harness_track() -> Arc<Track> {
    static TRACK: OnceLock<Arc<Track>> = OnceLock::new();
    TRACK.get_or_init(|| Track::builtin("speedway").expect("speedway is built in")).clone()
}

/// A byte stream that reads `input` and then reports the peer gone; what is written is
/// dropped. Reads come in pieces of at most 1016 bytes, as websocket-sharp writes them, and none
/// reads past `pause_at`, where the peer waits for an answer.
struct ScriptedStream<'a> {
    input: &'a [u8],
    pause_at: usize,
    at: usize,
}

impl Read for ScriptedStream<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let end = if self.at < self.pause_at { self.pause_at } else { self.input.len() };
        let n = buf.len().min(end - self.at).min(1016);
        buf[..n].copy_from_slice(&self.input[self.at..self.at + n]);
        self.at += n;
        Ok(n)
    }
}

impl Write for ScriptedStream<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}
