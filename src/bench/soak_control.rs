//! The soak's controls: what the machine alone does to its numbers, so that a minute whose
//! redraw p99 rose can be told apart as the work growing or the machine slowing.
//!
//! - A fixed redraw: the drive screen of an app frozen on two camera frames, drawn in turn (so
//!   each draw re-encodes the camera, as the loop's draw after every new frame does) on the
//!   script's thread beside the real loop. Its work never changes; its time changes only with
//!   the machine.
//! - The machine's CPU time each minute, from `/proc/stat`: the share the hypervisor took for
//!   other guests (steal), and the share other processes on this machine used.

use std::sync::Arc;
use std::time::Instant;

use ratatui::Terminal;
use ratatui::backend::TestBackend;

use crate::input::Keymap;
use crate::link::{DrivenBy, LinkEvent, LinkFrame, LinkInfo};
use crate::sim::Controls;
use crate::sim::camera::Renderer;
use crate::sim::simulator::{CameraRequest, SimConfig, Simulator};
use crate::sim::track::Track;
use crate::tui::App;
use crate::tui::event::Event;
use crate::tui::session::{resident_vec, thread_cpu_seconds};
use crate::tui::widgets::camera::CameraPane;

/// The fixed redraw and its samples: when each finished (seconds from the soak's start), its
/// wall time and the CPU time its thread spent on it (where the OS tells it), seconds.
pub(super) struct RedrawControl {
    app: App,
    frames: [LinkFrame; 2],
    terminal: Terminal<TestBackend>,
    pane: CameraPane,
    draws: u64,
    origin: Instant,
    pub(super) wall: Vec<(f64, f64)>,
    pub(super) cpu: Vec<(f64, f64)>,
}

impl RedrawControl {
    /// The drive screen at `size` of an app that has seen `track` from two points of a lap,
    /// with room for `samples` samples made up front (the soak watches the memory).
    pub(super) fn new(
        track: &Arc<Track>,
        size: (u16, u16),
        origin: Instant,
        samples: usize,
    ) -> anyhow::Result<Self> {
        let mut app = App::new(Keymap::default_keymap(), 30.0, 20.0);
        app.update(0.0, Event::Link(LinkEvent::Ready(LinkInfo::built_in(track))));
        let mut sim = Simulator::new(track.clone(), SimConfig::default());
        let mut renderer = Renderer::new();
        let mut frame_after = |steps: u32| {
            for _ in 0..steps {
                sim.step(Controls { throttle: 0.5, ..Controls::default() });
            }
            LinkFrame {
                frame: sim.frame(&mut renderer, CameraRequest::CENTER_JPEG),
                executed: Controls::default(),
                by: DrivenBy::Pilot,
                laps: Vec::new(),
                incidents: Vec::new(),
                practice_tries: Vec::new(),
                current_lap: Some(*sim.race().current_lap()),
                input_latency_s: None,
            }
        };
        let frames = [frame_after(300), frame_after(300)];
        let terminal = Terminal::new(TestBackend::new(size.0, size.1))?;
        let pane = CameraPane::halfblocks();
        Ok(Self {
            app,
            frames,
            terminal,
            pane,
            draws: 0,
            origin,
            wall: resident_vec(samples, (0.0, 0.0)),
            cpu: resident_vec(samples, (0.0, 0.0)),
        })
    }

    /// Shows the next of the two frames (numbered anew, so the camera is encoded again) and
    /// times one draw of the screen.
    pub(super) fn sample(&mut self) -> anyhow::Result<()> {
        let mut frame = self.frames[(self.draws % 2) as usize].clone();
        frame.frame.seq = self.draws;
        self.draws += 1;
        let t = self.origin.elapsed().as_secs_f64();
        self.app.update(t, Event::Link(LinkEvent::Frame(Box::new(frame))));
        let (app, pane) = (&self.app, &mut self.pane);
        let cpu_before = thread_cpu_seconds();
        let started = Instant::now();
        self.terminal.draw(|f| {
            crate::tui::screens::drive::render(app, pane, f.area(), f.buffer_mut());
        })?;
        let wall = started.elapsed().as_secs_f64();
        let end = self.origin.elapsed().as_secs_f64();
        self.wall.push((end, wall));
        if let (Some(before), Some(after)) = (cpu_before, thread_cpu_seconds()) {
            self.cpu.push((end, after - before));
        }
        Ok(())
    }
}

/// The machine's CPU clock ticks at one moment: in all, idle (with waiting for I/O), stolen by
/// the hypervisor, and this process's own.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct CpuTicks {
    total: u64,
    idle: u64,
    steal: u64,
    own: u64,
}

impl CpuTicks {
    /// Now, or `None` where `/proc` does not say.
    pub(super) fn now() -> Option<Self> {
        let stat = std::fs::read_to_string("/proc/stat").ok()?;
        let own = std::fs::read_to_string("/proc/self/stat").ok()?;
        Self::parse(&stat, &own)
    }

    fn parse(stat: &str, own: &str) -> Option<Self> {
        let fields: Vec<u64> = stat
            .lines()
            .next()?
            .strip_prefix("cpu ")?
            .split_whitespace()
            .map(|f| f.parse().ok())
            .collect::<Option<_>>()?;
        // user nice system idle iowait irq softirq steal (guest time is inside user already).
        let [user, nice, system, idle, iowait, irq, softirq, steal] = *fields.get(..8)? else {
            return None;
        };
        Some(Self {
            total: user + nice + system + idle + iowait + irq + softirq + steal,
            idle: idle + iowait,
            steal,
            own: super::process_cpu_ticks(own)?,
        })
    }

    /// From `self` to `later`: the percent of the machine's CPU time stolen, and the percent
    /// that processes other than this one used.
    pub(super) fn shares_until(self, later: Self) -> MachineShares {
        let total = later.total.saturating_sub(self.total).max(1) as f64;
        let busy = (later.total - later.idle - later.steal)
            .saturating_sub(self.total - self.idle - self.steal);
        let own = later.own.saturating_sub(self.own);
        MachineShares {
            steal_pct: 100.0 * later.steal.saturating_sub(self.steal) as f64 / total,
            other_processes_pct: 100.0 * busy.saturating_sub(own) as f64 / total,
        }
    }
}

/// How the machine's CPU time went in a stretch, percent of all of it (every core).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MachineShares {
    /// Taken by the hypervisor for other guests.
    pub steal_pct: f64,
    /// Used by processes other than this one.
    pub other_processes_pct: f64,
}

#[cfg(test)]
mod tests {
    use super::CpuTicks;

    const OWN: &str = "4242 (pitwall bench) S 1 2 3 4 5 6 7 8 9 10 300 100 0 0";

    #[test]
    fn the_shares_come_from_the_tick_differences() {
        let stat = |user: u64, idle: u64, steal: u64| {
            format!("cpu  {user} 0 100 {idle} 0 0 0 {steal} 0 0\ncpu0 1 2 3 4 5 6 7 8 0 0\n")
        };
        let own = |ticks: u64| OWN.replace("300 100", &format!("{ticks} 0"));
        let before = CpuTicks::parse(&stat(1000, 5000, 10), &own(400)).unwrap();
        // 1000 ticks pass: 600 busy (of them 450 this process's), 300 idle, 100 stolen.
        let after = CpuTicks::parse(&stat(1600, 5300, 110), &own(850)).unwrap();
        let shares = before.shares_until(after);
        assert!((shares.steal_pct - 10.0).abs() < 1e-9, "{shares:?}");
        assert!((shares.other_processes_pct - 15.0).abs() < 1e-9, "{shares:?}");
    }

    #[test]
    fn a_line_it_cannot_read_gives_none() {
        assert!(CpuTicks::parse("intr 1 2 3\n", OWN).is_none());
        assert!(CpuTicks::parse("cpu  1 2 3\n", OWN).is_none());
        assert!(CpuTicks::parse("cpu  1 2 3 4 5 6 7 8\n", "no parenthesis").is_none());
    }
}
