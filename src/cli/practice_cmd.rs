//! `pitwall record --model FILE --practice-failures EVAL.json`: the DAgger ride-along over the
//! stretches before an evaluation's failures only, so that a study can set targeted practice
//! against whole laps of ride-along at the same number of frames.

use std::ops::ControlFlow;
use std::path::Path;

use anyhow::{Context, bail};

use super::RecordArgs;
use crate::eval::protocol::EvalReport;
use crate::recording::Recorder;
use crate::recording::edits::{Edit, FrameRange};
use crate::sim::practice::{Failure, Stretch, practice_tag};
use crate::sim::practice_run::{PracticePlan, PracticeReport, run_practice};
use crate::sim::run::{RunOptions, RunReport};

/// What a practice ride recorded, for the session's tags and the report.
pub(super) struct PracticeRide {
    /// The tries.
    pub(super) report: PracticeReport,
    /// The drive as a run (no laps: practice drives stretches).
    pub(super) run: RunReport,
    /// Takeovers by the expert.
    pub(super) interventions: u32,
    /// Each recorded frame's time and intervention, for the intervention tags.
    pub(super) frames: Vec<(f64, Option<u32>)>,
    /// Each recorded frame's failure, for the `practice-N` tags.
    pub(super) failures: Vec<u32>,
}

/// The stretches before the failures in the evaluation report at `path`, numbered in the
/// report's order from 1 (as `pitwall eval` lists them).
pub(super) fn stretches(
    path: &Path,
    options: &RunOptions,
    past_m: f64,
) -> anyhow::Result<Vec<Stretch>> {
    if !(past_m.is_finite() && past_m >= 0.0) {
        bail!("--practice-past {past_m} must be a distance in metres, 0 or more");
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let report: EvalReport = serde_json::from_str(&text).with_context(|| {
        format!("{} is not the report of `pitwall eval --json`", path.display())
    })?;
    if report.track != options.track.name {
        bail!(
            "{} evaluated on {}, not on {} (--track)",
            path.display(),
            report.track,
            options.track.name
        );
    }
    let length = options.track.length();
    let stretches: Vec<Stretch> = (1..)
        .zip(&report.incidents)
        .filter_map(|(id, incident)| {
            Stretch::before(Failure { id, incident: *incident }, length, past_m)
        })
        .collect();
    if stretches.is_empty() {
        bail!(
            "{} lists no failure to practise from ({} incidents; a report from before pitwall \
             kept the state before each has none: evaluate again)",
            path.display(),
            report.incidents.len()
        );
    }
    Ok(stretches)
}

/// Rides along over `stretches` with the model at `model`, recording into `recorder`.
pub(super) fn ride(
    args: &RecordArgs,
    model: &Path,
    stretches: Vec<Stretch>,
    options: &RunOptions,
    recorder: &Recorder,
) -> anyhow::Result<PracticeRide> {
    let (mut driver, note) = super::ride_along::dagger_driver(args, model, options)?;
    let plan = PracticePlan { stretches, frames: args.practice_frames };
    let (mut frames, mut failures) = (Vec::new(), Vec::new());
    let mut max_speed: f64 = 0.0;
    let report = run_practice(options, &plan, &mut driver, |frame, command, failure| {
        let recorded = super::ride_along::noted_frame(frame, command, &note);
        max_speed = max_speed.max(frame.speed_mph);
        frames.push((recorded.t, recorded.intervention));
        failures.push(failure);
        match recorder.submit(recorded) {
            Ok(()) => ControlFlow::Continue(()),
            Err(_) => ControlFlow::Break(()),
        }
    });
    super::ride_along::report_model_errors(&driver);
    let run = RunReport {
        track: options.track.name.clone(),
        laps: Vec::new(),
        incidents: Vec::new(),
        max_speed_mph: max_speed,
        sim_s: report.sim_s,
        wall_s: report.wall_s,
        frames: report.frames,
        completed: true,
    };
    Ok(PracticeRide { report, run, interventions: driver.interventions(), frames, failures })
}

/// `practice-N` on each run of frames practising failure N; `failures` holds each recorded
/// frame's failure, from the session's frame `base` on.
pub(super) fn practice_tags(failures: &[u32], base: usize) -> Vec<Edit> {
    let mut edits = Vec::new();
    let mut start = 0;
    for end in 1..=failures.len() {
        if end == failures.len() || failures[end] != failures[start] {
            edits.push(Edit::Tag {
                range: FrameRange::new(base + start, base + end),
                tag: practice_tag(failures[start]),
            });
            start = end;
        }
    }
    edits
}

/// "12 tries over 3 failures: 9 cleared, 2 collided, 1 stalled".
pub(super) fn summary(report: &PracticeReport) -> String {
    use crate::sim::practice::TryOutcome;
    let count = |o| report.tries.iter().filter(|t| t.outcome == o).count();
    let mut failures: Vec<u32> = report.tries.iter().map(|t| t.failure).collect();
    failures.sort_unstable();
    failures.dedup();
    format!(
        "{} tries over {} failures: {} cleared, {} collided, {} stalled",
        report.tries.len(),
        failures.len(),
        count(TryOutcome::Cleared),
        count(TryOutcome::Collided),
        count(TryOutcome::Stalled)
    )
}
