//! The DAgger ride-along driver that `pitwall record --model` builds from its arguments, for
//! whole laps (`record_cmd`) and for the stretches before an evaluation's failures
//! (`practice_cmd`).

use anyhow::bail;

use super::RecordArgs;
use crate::dagger::{DaggerConfig, DaggerDriver, NoteCell, Takeover};
use crate::model::pilot::load_policy;
use crate::recording::{ControlMode, RecordedFrame};
use crate::sim::car::MPS_PER_MPH;
use crate::sim::expert::{Expert, SpeedMode};
use crate::sim::run::RunOptions;
use crate::sim::{Controls, Frame};

/// The ride-along driver for `--model` and the cell with its latest frame's note.
pub(super) fn dagger_driver(
    args: &RecordArgs,
    path: &std::path::Path,
    options: &RunOptions,
) -> anyhow::Result<(DaggerDriver, NoteCell)> {
    if !(0.0..=1.0).contains(&args.beta) {
        bail!("--beta {} is out of range (0 to 1)", args.beta);
    }
    if !(args.takeover_offset.is_finite() && args.takeover_offset > 0.0) {
        bail!("--takeover-offset {} must be a positive distance in metres", args.takeover_offset);
    }
    let set_speed = match options.expert.speed {
        SpeedMode::Cruise { set_mps } => set_mps / MPS_PER_MPH,
        SpeedMode::Race => options.sim.speed_cap_mph,
    };
    let policy = load_policy(path, set_speed)?;
    let expert =
        Expert::new(&options.track, options.expert, options.sim.car, set_speed * MPS_PER_MPH);
    let config = DaggerConfig {
        beta: args.beta,
        takeover: (!args.no_takeover)
            .then(|| Takeover { offset_m: args.takeover_offset, ..Takeover::default() }),
        seed: args.drive.seed,
    };
    Ok(DaggerDriver::new(policy, expert, config))
}

/// The frame to record for `frame`, driven with `command`, with what the ride-along noted on it
/// (who drove, the expert's label, the model's command, the intervention).
pub(super) fn noted_frame(frame: &Frame, command: Controls, note: &NoteCell) -> RecordedFrame {
    let mut recorded = RecordedFrame::from_sim(frame, ControlMode::Dagger, command);
    if let Some(n) = note.borrow().filter(|n| n.seq == frame.seq) {
        recorded.control = n.control;
        recorded.expert = Some(n.expert);
        recorded.model = n.model;
        recorded.intervention = n.intervention;
    }
    recorded
}

/// Says on stderr how many frames the model could not decide on, if any.
pub(super) fn report_model_errors(driver: &DaggerDriver) {
    if let Some(first) = driver.errors.first() {
        eprintln!(
            "pitwall: the model could not decide on {} frames; the expert drove them (first: \
             {first})",
            driver.errors.len()
        );
    }
}
