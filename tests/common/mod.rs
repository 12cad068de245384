//! Helpers shared by the tests: real JPEG bytes, sessions written by the real recorder, and
//! the drive screen's real loop run by a script.

#![allow(dead_code, reason = "each test binary uses its own subset")]

pub mod python;

use std::path::Path;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, channel};

use pitwall::recording::{
    ControlMode, RecordedFrame, Recorder, RecorderEvent, SessionDriver, SessionInfo,
};
use pitwall::sim::Controls;
use pitwall::sim::camera::encode_jpeg;

/// A real 320x160 JPEG whose pixels depend on `seed`, so images can be told apart.
pub fn jpeg(seed: u32) -> Arc<[u8]> {
    let (w, h) = (320u32, 160u32);
    let mut rgb = Vec::with_capacity((w * h * 3) as usize);
    for y in 0..h {
        for x in 0..w {
            rgb.extend_from_slice(&[
                (x + seed * 7) as u8,
                (y * 2 + seed) as u8,
                ((x ^ y) + seed * 13) as u8,
            ]);
        }
    }
    encode_jpeg(&rgb, w, h)
}

/// The session metadata of a test recording.
pub fn info(started_unix_ms: i64) -> SessionInfo {
    SessionInfo {
        pitwall_version: "test".into(),
        speed_cap_mph: Some(30.0),
        set_speed_mph: Some(30.0),
        ..SessionInfo::builtin("speedway", 10.0, SessionDriver::Human).started_at(started_unix_ms)
    }
}

/// Frame `i` of a synthetic drive: steering follows a slow sine, every camera present.
pub fn frame(i: u64) -> RecordedFrame {
    let steering = (i as f64 / 10.0).sin() * 0.5;
    let executed = Controls { steering, throttle: 0.5 + 0.001 * i as f64, brake: 0.0 };
    RecordedFrame {
        t: i as f64 * 0.1,
        jpeg: [
            Some(jpeg(i as u32 * 3)),
            Some(jpeg(i as u32 * 3 + 1)),
            Some(jpeg(i as u32 * 3 + 2)),
        ],
        control: if i % 7 == 3 { ControlMode::Autonomous } else { ControlMode::Manual },
        expert: Some(executed),
        model: (i % 7 == 3).then_some(Controls { steering: -0.25, throttle: 0.4, brake: 0.0 }),
        executed,
        speed_mph: 20.0 + i as f64 * 0.125,
        lap: Some((i / 40) as u32),
        lateral_offset_m: Some(0.5 - i as f64 * 0.01),
        off_edge: Some(i.is_multiple_of(11)),
        collision: Some(false),
        // Frames 20..25 are the session's second intervention.
        intervention: (20..25).contains(&i).then_some(2),
        model_file: (i % 7 == 3).then(|| std::sync::Arc::from("models/lap3.safetensors")),
        s_m: None,
    }
}

/// A recorder whose events arrive on the returned channel.
pub fn recorder(dir: &Path) -> (Recorder, Receiver<RecorderEvent>) {
    let (tx, rx) = channel();
    let sink = Box::new(move |e| {
        let _ = tx.send(e);
    });
    (Recorder::create(dir, &info(1_797_000_000_000), sink).unwrap(), rx)
}

/// Records `frames` synthetic frames into a new session at `dir`.
pub fn write_session(dir: &Path, frames: u64) {
    let (recorder, _events) = recorder(dir);
    for i in 0..frames {
        recorder.submit(frame(i)).unwrap();
    }
    recorder.finish().unwrap();
}

/// A test's prerequisite is missing: under `CI=true` that fails the test with `why`; elsewhere
/// the skip is written straight to the terminal's stderr, past the harness's capture, so that
/// `cargo test` shows it beside the test's `ok`.
pub fn skip_or_fail(why: &str) {
    use std::io::Write as _;
    assert!(std::env::var("CI").as_deref() != Ok("true"), "{why} (under CI=true this fails)");
    let _ = writeln!(std::io::stderr(), "SKIPPED: {why}");
}

/// The names of the threads of process `pid` (`"self"`: this one), sorted, from
/// `/proc/PID/task/*/comm`.
pub fn thread_names(pid: &str) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(format!("/proc/{pid}/task"))
        .unwrap_or_else(|e| panic!("/proc/{pid}/task: {e}"))
        .flatten()
        .filter_map(|task| std::fs::read_to_string(task.path().join("comm")).ok())
        .map(|name| name.trim().to_owned())
        .collect();
    names.sort();
    names
}

/// Runs the drive screen's real loop on `terminal` with the built-in simulator on the speedway,
/// the default keymap and half blocks, `script` playing the user, recording what the loop did;
/// returns the final state and the trace.
pub fn drive_scripted<B>(
    terminal: &mut ratatui::Terminal<B>,
    workspace: &Path,
    script: Box<dyn FnOnce(pitwall::tui::event::EventSender) + Send>,
) -> (pitwall::tui::App, pitwall::tui::Trace)
where
    B: ratatui::backend::Backend + Send,
    B::Error: Send + Sync + 'static,
{
    let options = pitwall::tui::DriveOptions::builtin("speedway", workspace.to_owned());
    let track = pitwall::sim::track::Track::builtin("speedway").unwrap();
    let mut trace = pitwall::tui::Trace::default();
    let app = pitwall::tui::session::drive_traced(
        terminal,
        &options,
        pitwall::input::Keymap::default_keymap(),
        &track,
        pitwall::tui::widgets::camera::CameraPane::halfblocks(),
        pitwall::tui::Inputs::Scripted(script),
        Some(&mut trace),
    )
    .unwrap();
    (app, trace)
}
