//! Recording benchmarks: the writer's load while it records three cameras at 10 Hz, and the
//! time to open a 50,000-frame session (index only). Both write to a scratch folder under the
//! system temporary directory and remove it afterwards.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use super::Effort;
use crate::recording::{
    ControlMode, RecordedFrame, Recorder, Session, SessionDriver, SessionInfo, SyncPolicy,
};
use crate::sim::Controls;
use crate::sim::camera::{CameraId, CameraSpec, HEIGHT, Pose, Renderer, WIDTH, encode_jpeg};
use crate::sim::track::{Track, TrackPoint};

/// Frames in the session-open benchmark.
pub const OPEN_FRAMES: u64 = 50_000;
/// Frames in the writer benchmark (30 s of recording).
const WRITER_FRAMES: usize = 300;

/// A scratch folder removed on drop.
/// A scratch folder under the system's temporary folder, removed when dropped.
pub(super) struct Scratch(pub(super) PathBuf);

impl Scratch {
    pub(super) fn new(what: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("pitwall-bench-{what}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        Self(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn info() -> SessionInfo {
    SessionInfo {
        speed_cap_mph: Some(80.0),
        set_speed_mph: Some(80.0),
        ..SessionInfo::builtin("speedway", 10.0, SessionDriver::Other("bench".into()))
    }
}

fn frame(i: u64, jpeg: [Arc<[u8]>; 3]) -> RecordedFrame {
    let executed = Controls { steering: (i as f64 * 0.01).sin() * 0.3, throttle: 0.6, brake: 0.0 };
    RecordedFrame {
        t: i as f64 * 0.1,
        jpeg: jpeg.map(Some),
        control: ControlMode::Manual,
        expert: Some(executed),
        executed,
        speed_mph: 79.5,
        lap: Some(0),
        lateral_offset_m: Some(-1.25),
        off_edge: Some(false),
        collision: Some(false),
        ..RecordedFrame::default()
    }
}

pub(super) fn record(dir: &Path, frames: u64, images: &[[Arc<[u8]>; 3]]) -> Option<f64> {
    record_synced(dir, frames, images, SyncPolicy::default())
}

fn record_synced(
    dir: &Path,
    frames: u64,
    images: &[[Arc<[u8]>; 3]],
    sync: SyncPolicy,
) -> Option<f64> {
    let recorder = Recorder::create_synced(dir, &info(), Box::new(drop), sync).ok()?;
    for i in 0..frames {
        recorder.submit(frame(i, images[i as usize % images.len()].clone())).ok()?;
    }
    recorder.finish().ok().map(|s| s.busy_s)
}

/// Percent of one core the writer is busy while recording real 320x160 JPEGs from three
/// cameras at 10 Hz: its busy time (which includes any I/O wait, so it bounds CPU use from
/// above) over the recorded time, synced as `sync` says (the default's syncs every second of
/// driving are in it). `NaN` if the scratch folder cannot be written.
pub fn writer_busy_pct_3cam_10hz(track: &Track, effort: Effort, sync: SyncPolicy) -> f64 {
    let frames = effort.count(WRITER_FRAMES) as u64;
    let mut renderer = Renderer::new();
    let mut rgb = vec![0u8; WIDTH * HEIGHT * 3];
    let images: Vec<[Arc<[u8]>; 3]> = (0..20)
        .map(|k| {
            let s = f64::from(k) * track.length() / 20.0;
            let p = track.line.world(TrackPoint { s, d: 0.0 });
            let pose = Pose { x: p[0], y: p[1], heading: track.line.heading_at(s) };
            CameraId::ALL.map(|id| {
                renderer.render_into(track, pose, &CameraSpec::dashboard(id), &mut rgb);
                encode_jpeg(&rgb, WIDTH as u32, HEIGHT as u32)
            })
        })
        .collect();
    let scratch = Scratch::new("writer");
    record_synced(&scratch.0, frames, &images, sync)
        .map_or(f64::NAN, |busy| 100.0 * busy / (frames as f64 * 0.1))
}

/// Median milliseconds to open a [`OPEN_FRAMES`]-frame three-camera session (a tenth of it at
/// [`Effort::Quick`]; index, sidecar, image listing; no decoding), over three opens. The
/// session is written by the real recorder with tiny JPEGs so that setting it up stays quick.
pub fn session_open_ms(effort: Effort) -> f64 {
    let frames = effort.count(OPEN_FRAMES as usize) as u64;
    let tiny: Arc<[u8]> = encode_jpeg(&[128; 8 * 8 * 3], 8, 8);
    let scratch = Scratch::new("open");
    if record(&scratch.0, frames, &[[tiny.clone(), tiny.clone(), tiny]]).is_none() {
        return f64::NAN;
    }
    let mut times: Vec<f64> = (0..3)
        .map(|_| {
            let t = Instant::now();
            let session = Session::open(&scratch.0);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            match session {
                Ok(s) if s.len() as u64 == frames => ms,
                _ => f64::NAN,
            }
        })
        .collect();
    super::median(&mut times)
}
