//! Evaluation benchmarks on a model trained here as a user trains one: `pitwall record` one
//! expert lap of the speedway at 60 mph with three cameras, `pitwall train` four epochs. Then
//! the real evaluation: its real-time factor over two laps at 40 mph (one process, center
//! camera, the loaded model at 10 Hz), and a six-speed sweep (30 to 80 mph, two laps each) timed
//! one speed after the other and with the speeds side by side on the cores, which must give the
//! same rows.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

use anyhow::{Context, bail};

use super::Effort;
use crate::eval::{EvalConfig, EvalReport, Verdict, evaluate, sweep};
use crate::sim::race::LapRecord;
use crate::sim::track::Track;

/// The speeds of the timed sweep, mph.
pub const SWEEP_MPH: [f64; 6] = [30.0, 40.0, 50.0, 60.0, 70.0, 80.0];

/// What the evaluation benchmarks measured.
#[derive(Debug, Clone, Copy)]
pub struct EvalBench {
    /// Simulated seconds per wall second of one evaluation.
    pub realtime_factor: f64,
    /// The six-speed sweep, speeds side by side, wall seconds.
    pub sweep_s: f64,
    /// The same sweep one speed after the other, wall seconds.
    pub sweep_serial_s: f64,
}

/// Records and trains a model in `dir` with `exe`, then times the evaluation and the sweeps.
/// At [`Effort::Quick`] the lap is the shorter lake's at 40 mph with the center camera alone,
/// training is one epoch of 300 frames, and every run is one lap.
pub fn measure(exe: &Path, dir: &Path, effort: Effort) -> anyhow::Result<EvalBench> {
    let session = dir.join("lap1");
    let model = dir.join("lap1.safetensors");
    // The quick run records the center camera alone (the side cameras are two thirds of the
    // lap's rendering and encoding) and trains on 300 of its frames without them.
    let (track, speed, laps, record, train): (_, _, _, &[&str], &[&str]) = match effort {
        Effort::Full => ("speedway", "60", 2, &[], &["--epochs", "4"]),
        Effort::Quick => (
            "lake",
            "40",
            1,
            &["--cameras", "center"],
            &["--epochs", "1", "--frames", "300", "--side-correction", "0"],
        ),
    };
    run(exe, "record", |c| {
        c.args(record)
            .args(["--expert", "--track", track, "--laps", "1", "--speed", speed])
            .args(["--no-history", "--out"])
            .arg(&session)
    })?;
    run(exe, "train", |c| c.arg(&session).args(train).args(["--no-history", "--out"]).arg(&model))?;

    let track = Track::builtin(track)?;
    let config = EvalConfig { track, laps, set_speed_mph: Some(40.0), speed_cap_mph: 40.0 };
    let one = evaluate(&model, &config)?;
    let realtime_factor = one.sim_s / one.wall_s.max(1e-9);

    let timed = |jobs: usize| -> anyhow::Result<(f64, Vec<EvalReport>)> {
        let started = Instant::now();
        let report = sweep(&model, &config, &SWEEP_MPH, jobs, |_| {})?;
        Ok((started.elapsed().as_secs_f64(), report.rows))
    };
    let (sweep_serial_s, serial) = timed(1)?;
    let (sweep_s, side_by_side) = timed(crate::threads::cores())?;
    let outcome = |rows: &[EvalReport]| -> Vec<(Verdict, Vec<LapRecord>, f64)> {
        rows.iter().map(|r| (r.verdict.clone(), r.laps.clone(), r.mean_abs_offset_m)).collect()
    };
    if outcome(&serial) != outcome(&side_by_side) {
        bail!("the sweep's speeds side by side gave other rows than one after the other");
    }
    Ok(EvalBench { realtime_factor, sweep_s, sweep_serial_s })
}

/// Runs `pitwall COMMAND` with the arguments `args` adds, its output discarded.
fn run(
    exe: &Path,
    command: &str,
    args: impl FnOnce(&mut Command) -> &mut Command,
) -> anyhow::Result<()> {
    let mut pitwall = Command::new(exe);
    pitwall.arg(command).stdin(Stdio::null()).stdout(Stdio::null());
    let status =
        args(&mut pitwall).status().with_context(|| format!("cannot start {}", exe.display()))?;
    if !status.success() {
        bail!("pitwall {command} failed ({status})");
    }
    Ok(())
}
