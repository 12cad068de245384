//! A live evaluation's state: the method's protocol (the same as `pitwall eval`) run on the
//! drive screen, and where it is, for the header badge and the lap panel. The drive screen's
//! `evaluate` action runs it (see `tui::drive::evaluation`).

use crate::sim::race::Incident;
use crate::tui::control::Mode;

/// Laps the live evaluation drives (the method's protocol).
pub const LAPS: u32 = 5;

/// A live evaluation in progress.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveEval {
    /// Completed laps (of the lap panel) before timing started; `None` until the first crossing.
    pub first_lap: Option<usize>,
    /// The lap a collision happened in, if one did.
    pub collision_lap: Option<u32>,
    /// Interventions when timing started.
    pub interventions_at_start: u32,
    /// Sum of |lateral offset| and frames, for the mean distance from the centerline.
    pub offset_sum: f64,
    /// Frames timed.
    pub frames: u64,
    /// Wall time it started.
    pub started_t: f64,
    /// The evaluation started the recording (and stops it at the end).
    pub recorded: bool,
    /// The recording's frame where a collision failed the run.
    pub failure_frame: Option<u64>,
    /// Who drove before: the car goes back to them at the end.
    pub driver_before: Mode,
    /// Edge excursions and collisions since timing started, laps counted from the first.
    pub incidents: Vec<Incident>,
}

/// Where a live evaluation is, for the header badge and the lap panel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EvalProgress {
    /// Timing starts at the next start/finish crossing, this far ahead (when known).
    WaitingForTheLine {
        /// Metres to the line.
        metres: Option<f64>,
    },
    /// Timing a lap (1-based) of [`LAPS`].
    Lap(u32),
}

impl EvalProgress {
    /// "waiting for the line, 120 m", "lap 2/5".
    pub fn describe(self) -> String {
        match self {
            Self::WaitingForTheLine { metres: Some(m) } => {
                format!("waiting for the line, {m:.0} m")
            }
            Self::WaitingForTheLine { metres: None } => "waiting for the line".into(),
            Self::Lap(n) => format!("lap {n}/{LAPS}"),
        }
    }
}
