//! The drive screen under load: the real loop (built-in sim, recorder with three cameras,
//! 30 fps redraws of the full screen into a `TestBackend`) driven by a scripted "expert" who
//! presses a driving key every 125 ms, for a fixed time with recording on.
//!
//! Measured: key event (stamped when sent, as the terminal-input thread stamps a real key) to
//! its command entering the simulator thread's channel; the loop's hand-over of each screen (the
//! state's snapshot given to the painter thread); the painter's redraw from it (layout, widgets,
//! the camera's half-block encoding) and its write (the buffer diff; a real terminal adds its
//! own time); the process's CPU use (all threads: sim, renderer, recorder, UI) while driving at
//! 10 Hz.

use std::time::{Duration, Instant};

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::Terminal;
use ratatui::backend::TestBackend;

use crate::input::Keymap;
use crate::tui::event::{Event, EventSender, Input};
use crate::tui::session::drive_traced;
use crate::tui::widgets::camera::CameraPane;
use crate::tui::{App, DriveOptions, Inputs, Trace};

/// What [`measure`] found.
#[derive(Debug, Clone, Copy)]
pub struct DriveBench {
    /// Key to simulator, median, ms.
    pub key_to_sim_ms_p50: f64,
    /// Key to simulator, 99th percentile, ms.
    pub key_to_sim_ms_p99: f64,
    /// The loop's hand-over of one screen, median, ms.
    pub handover_ms_p50: f64,
    /// The same, 99th percentile, ms.
    pub handover_ms_p99: f64,
    /// One redraw at 80x24 on the painter's thread, median, ms.
    pub redraw_ms_p50: f64,
    /// One redraw, 99th percentile, ms.
    pub redraw_ms_p99: f64,
    /// The painter's write of one screen to the test terminal, median, ms.
    pub paint_ms_p50: f64,
    /// The same, 99th percentile, ms.
    pub paint_ms_p99: f64,
    /// Percent of one core the whole process used.
    pub cpu_pct: f64,
    /// Frames the UI received per second.
    pub frames_per_s: f64,
}

/// Runs the drive screen's real loop on `options` into a test buffer of `size`, with `script`
/// playing the user, until the script quits; `trace`, when given, records what the loop did.
pub(super) fn drive_scripted(
    options: &DriveOptions,
    (width, height): (u16, u16),
    script: Box<dyn FnOnce(EventSender) + Send>,
    trace: Option<&mut Trace>,
) -> anyhow::Result<App> {
    let track = options.track_in_world()?;
    let mut terminal = Terminal::new(TestBackend::new(width, height))?;
    drive_traced(
        &mut terminal,
        options,
        Keymap::default_keymap(),
        &track,
        CameraPane::halfblocks(),
        Inputs::Scripted(script),
        trace,
    )
}

/// User plus system CPU seconds of this process (Linux), from /proc/self/stat.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    Some(super::process_cpu_ticks(&stat)? as f64 / 100.0)
}

/// Drives for `seconds` with recording on; `None` if the loop failed.
pub fn measure(seconds: f64) -> Option<DriveBench> {
    let workspace =
        std::env::temp_dir().join(format!("pitwall-bench-drive-{}", std::process::id()));
    let options = DriveOptions::builtin("speedway", workspace.clone());
    let script = Box::new(move |events: EventSender| {
        let key = |c| Event::Input(Input::Key(KeyEvent::new(c, KeyModifiers::NONE)));
        events.send(key(KeyCode::Char('r')));
        let end = Instant::now() + Duration::from_secs_f64(seconds);
        let keys = [KeyCode::Up, KeyCode::Up, KeyCode::Left, KeyCode::Up, KeyCode::Right];
        let mut i = 0;
        while Instant::now() < end {
            events.send(key(keys[i % keys.len()]));
            i += 1;
            std::thread::sleep(Duration::from_millis(125));
        }
        events.send(key(KeyCode::Char('q')));
    });
    let cpu_before = cpu_seconds();
    let started = Instant::now();
    let mut trace = Trace::timings_for(seconds + 5.0);
    let app = drive_scripted(&options, (80, 24), script, Some(&mut trace));
    let wall = started.elapsed().as_secs_f64();
    let cpu = cpu_seconds().zip(cpu_before).map_or(f64::NAN, |(a, b)| 100.0 * (a - b) / wall);
    let _ = std::fs::remove_dir_all(&workspace);
    let app = app.ok()?;
    let t = &app.timing;
    let mut latency: Vec<f64> = trace.key_waits.iter().map(|w| (w.sent - w.t) * 1e3).collect();
    let ms = |samples: &[(f64, f64)]| samples.iter().map(|(_, s)| s * 1e3).collect::<Vec<_>>();
    let mut handover = ms(&trace.handovers);
    let mut redraw = ms(&trace.redraws);
    let mut paint: Vec<f64> = trace.paints.iter().map(|(_, s)| s * 1e3).collect();
    Some(DriveBench {
        key_to_sim_ms_p50: super::percentile(&mut latency, 0.5),
        key_to_sim_ms_p99: super::percentile(&mut latency, 0.99),
        handover_ms_p50: super::percentile(&mut handover, 0.5),
        handover_ms_p99: super::percentile(&mut handover, 0.99),
        redraw_ms_p50: super::percentile(&mut redraw, 0.5),
        redraw_ms_p99: super::percentile(&mut redraw, 0.99),
        paint_ms_p50: super::percentile(&mut paint, 0.5),
        paint_ms_p99: super::percentile(&mut paint, 0.99),
        cpu_pct: cpu,
        frames_per_s: t.frames_received as f64 / wall,
    })
}
