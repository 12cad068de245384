//! The review screen on a generated 50,000-frame three-camera session: open time, the latency
//! of stepping one frame (key to the new frame's image drawn), and 4x playback.
//!
//! The session is written by the real recorder with tiny images, then every image file is
//! replaced by a hard link to one of 60 real rendered 320x160 camera JPEGs, so decoding costs
//! what it costs on a real recording without writing a gigabyte of images.

use std::time::{Duration, Instant};

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::Terminal;
use ratatui::backend::TestBackend;

use super::recording::{OPEN_FRAMES, Scratch, record};
use crate::input::Keymap;
use crate::recording::reader::Session;
use crate::sim::camera::{CameraId, CameraSpec, HEIGHT, Pose, Renderer, WIDTH, encode_jpeg};
use crate::sim::track::{Track, TrackPoint};
use crate::tui::Inputs;
use crate::tui::Trace;
use crate::tui::event::{Event, EventSender, Input};
use crate::tui::review::ReviewApp;
use crate::tui::session::review;

/// What [`measure`] found (milliseconds, frames per second).
#[derive(Debug, Clone, Copy)]
pub struct ReviewBench {
    /// Session index plus review state (effective view, marks, diagnostics), median of three.
    pub open_ms: f64,
    /// Key to the next frame's image on screen, median.
    pub step_ms_p50: f64,
    /// The same, 99th percentile.
    pub step_ms_p99: f64,
    /// Frames drawn with their image per second while playing at 4x (40 is every frame).
    pub play_4x_fps: f64,
    /// Frames the 4x playhead passed that were never drawn with their image.
    pub play_4x_dropped: f64,
}

/// Frame steps timed.
const STEPS: usize = 200;

fn real_images(track: &Track, dir: &std::path::Path) -> Option<Vec<std::path::PathBuf>> {
    let mut renderer = Renderer::new();
    let mut rgb = vec![0u8; WIDTH * HEIGHT * 3];
    let mut files = Vec::new();
    for k in 0..20 {
        let s = f64::from(k) * track.length() / 20.0;
        let p = track.line.world(TrackPoint { s, d: 0.0 });
        let pose = Pose { x: p[0], y: p[1], heading: track.line.heading_at(s) };
        for id in CameraId::ALL {
            renderer.render_into(track, pose, &CameraSpec::dashboard(id), &mut rgb);
            let path = dir.join(format!("real_{k}_{}.jpg", id.name()));
            std::fs::write(&path, encode_jpeg(&rgb, WIDTH as u32, HEIGHT as u32)).ok()?;
            files.push(path);
        }
    }
    Some(files)
}

/// Runs the measurement (about 30 seconds); `None` when the scratch session cannot be made.
pub fn measure(track: &Track, effort: super::Effort) -> Option<ReviewBench> {
    let frames = effort.count(OPEN_FRAMES as usize);
    let steps = effort.count(STEPS);
    let play_s = effort.seconds(5.0);
    let scratch = Scratch::new("review");
    let tiny = encode_jpeg(&[128; 8 * 8 * 3], 8, 8);
    record(&scratch.0, frames as u64, &[[tiny.clone(), tiny.clone(), tiny]])?;
    let real_dir = scratch.0.with_extension("real");
    std::fs::create_dir_all(&real_dir).ok()?;
    let real = real_images(track, &real_dir)?;
    let session = Session::open(&scratch.0).ok()?;
    for (i, f) in session.frames.iter().enumerate() {
        for (c, image) in f.images.iter().enumerate() {
            let image = image.as_ref()?;
            std::fs::remove_file(&image.path).ok()?;
            std::fs::hard_link(&real[(i % 20) * 3 + c], &image.path).ok()?;
        }
    }
    let open_ms = review_open_ms(&scratch.0, frames);

    let script = Box::new(move |events: EventSender| {
        let key = |c| Event::Input(Input::Key(KeyEvent::new(c, KeyModifiers::NONE)));
        std::thread::sleep(Duration::from_millis(300));
        for _ in 0..steps {
            events.send(key(KeyCode::Right));
            std::thread::sleep(Duration::from_millis(50));
        }
        for c in [KeyCode::Char('+'), KeyCode::Char('+'), KeyCode::Char(' ')] {
            events.send(key(c));
        }
        std::thread::sleep(Duration::from_secs_f64(play_s));
        events.send(key(KeyCode::Char(' ')));
        events.send(key(KeyCode::Char('q')));
    });
    let mut terminal = Terminal::new(TestBackend::new(120, 36)).ok()?;
    let mut trace = Trace::default();
    review(
        &mut terminal,
        session,
        Keymap::default_keymap(),
        None,
        Inputs::Scripted(script),
        0,
        Some(&mut trace),
    )
    .ok()?;
    let _ = std::fs::remove_dir_all(&real_dir);

    let mut step_ms: Vec<f64> = (0..steps.min(trace.keys.len()))
        .filter_map(|k| {
            let pressed = trace.keys[k];
            trace
                .draws
                .iter()
                .find(|d| d.t >= pressed && d.cursor == k + 1 && d.image)
                .map(|d| (d.t - pressed) * 1e3)
        })
        .collect();
    let play_from = trace.keys.get(steps + 2).copied()?;
    let play_to = trace.keys.get(steps + 3).copied()?;
    let played: Vec<_> = trace.draws.iter().filter(|d| d.t > play_from && d.t <= play_to).collect();
    let (first, last) = (played.first()?.cursor, played.last()?.cursor);
    let shown: std::collections::BTreeSet<usize> =
        played.iter().filter(|d| d.image).map(|d| d.cursor).collect();
    let passed = last.saturating_sub(first) + 1;
    Some(ReviewBench {
        open_ms,
        step_ms_p50: super::median(&mut step_ms),
        step_ms_p99: super::percentile(&mut step_ms, 0.99),
        play_4x_fps: shown.len() as f64 / (play_to - play_from),
        play_4x_dropped: passed.saturating_sub(shown.len()) as f64,
    })
}

/// Median of three opens of the session in `dir` in the review screen (index, effective view,
/// marks and diagnostics), ms; NaN when an open fails or shows other than `frames` frames.
pub(super) fn review_open_ms(dir: &std::path::Path, frames: usize) -> f64 {
    let mut opens: Vec<f64> = (0..3)
        .map(|_| {
            let t = Instant::now();
            let s = Session::open(dir).map(std::sync::Arc::new);
            let app = s.map(|s| ReviewApp::new(Keymap::default_keymap(), s, None, None));
            let ms = t.elapsed().as_secs_f64() * 1e3;
            if app.is_ok_and(|a| a.len() == frames) { ms } else { f64::NAN }
        })
        .collect();
    super::median(&mut opens)
}
