//! The method's evaluation protocol: a model drives N laps (5 by default) on a track, at a set
//! speed (steering-only models, cruise control) or on its own throttle (two-head models, under
//! the speed cap). Criterion 1: every lap completed without a collision. Criterion 2: the
//! average lap time (ALT). Criterion 3, the edge check: whether a wheel went beyond an edge
//! line; excursions are counted and reported, they do not fail a run.

use std::ops::ControlFlow;
use std::path::Path;
use std::sync::Arc;

use crate::model::file::Model;
use crate::model::pilot::{ModelDriver, Policy};
use crate::model::pilotnet::HeadKind;
use crate::sim::expert::ExpertConfig;
use crate::sim::race::{Incident, LapRecord};
use crate::sim::run::{Pacing, RunOptions, run};
use crate::sim::simulator::{CameraRequest, SimConfig};
use crate::sim::track::Track;

/// How an evaluation runs.
#[derive(Debug, Clone)]
pub struct EvalConfig {
    /// The track.
    pub track: Arc<Track>,
    /// Laps (the method's 5).
    pub laps: u32,
    /// The cruise control's set speed, mph; `None` lets a two-head model use its own throttle.
    pub set_speed_mph: Option<f64>,
    /// The car's speed cap, mph.
    pub speed_cap_mph: f64,
}

/// The verdict on one run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Verdict {
    /// Criterion 1: all laps completed, no collision.
    pub pass: bool,
    /// Criterion 3: no wheel beyond an edge line in any lap.
    pub edge_check: bool,
    /// Why it failed, or "all N laps without a collision".
    pub reason: String,
}

/// Judges a run: `laps` completed (of `requested`), and the lap a collision ended the run in,
/// if one did.
pub fn judge(requested: u32, laps: &[LapRecord], collision_in_lap: Option<u32>) -> Verdict {
    let edge_check = laps.iter().all(|l| l.edge_excursions == 0);
    let collided =
        laps.iter().position(|l| l.collisions > 0).map(|i| i as u32 + 1).or(collision_in_lap);
    let (pass, reason) = match collided {
        Some(lap) => (false, format!("collision in lap {lap}")),
        None if (laps.len() as u32) < requested => {
            (false, format!("completed {} of {requested} laps (stopped or too slow)", laps.len()))
        }
        None => (true, format!("all {requested} laps without a collision")),
    };
    Verdict { pass, edge_check, reason }
}

/// Criterion 2 and the edge figures of a run's completed laps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LapSummary {
    /// Average lap time.
    pub alt_s: Option<f64>,
    /// Edge excursions.
    pub edge_excursions: u32,
    /// Edge excursions per lap.
    pub edge_excursions_per_lap: f64,
    /// Seconds beyond an edge line.
    pub edge_time_s: f64,
    /// Top speed over the laps.
    pub max_speed_mph: f64,
}

impl LapSummary {
    /// Summarises `laps`.
    pub fn of(laps: &[LapRecord]) -> Self {
        let n = laps.len();
        let edge_excursions = laps.iter().map(|l| l.edge_excursions).sum();
        Self {
            alt_s: (n > 0).then(|| laps.iter().map(|l| l.time_s).sum::<f64>() / n as f64),
            edge_excursions,
            edge_excursions_per_lap: if n > 0 {
                f64::from(edge_excursions) / n as f64
            } else {
                0.0
            },
            // A fold, not `sum`: an empty f64 sum is -0.0, which prints as "-0.0".
            edge_time_s: laps.iter().fold(0.0, |a, l| a + l.edge_time_s),
            max_speed_mph: laps.iter().map(|l| l.max_speed_mph).fold(0.0, f64::max),
        }
    }
}

/// What an evaluation found.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EvalReport {
    /// The model file.
    pub model: String,
    /// The track.
    pub track: String,
    /// The world evaluated in, when it is not the plain one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world: Option<crate::sim::world::World>,
    /// Laps asked for.
    pub laps_requested: u32,
    /// Set speed, mph, or `None` on the model's own throttle.
    pub set_speed_mph: Option<f64>,
    /// Speed cap, mph.
    pub speed_cap_mph: f64,
    /// Completed laps.
    pub laps: Vec<LapRecord>,
    /// Where each edge excursion and collision happened (lap, distance, turn or straight).
    #[serde(default)]
    pub incidents: Vec<Incident>,
    /// Criteria 1 and 3.
    pub verdict: Verdict,
    /// Criterion 2: average lap time over the completed laps.
    pub alt_s: Option<f64>,
    /// Edge excursions over the run.
    pub edge_excursions: u32,
    /// Edge excursions per completed lap.
    pub edge_excursions_per_lap: f64,
    /// Seconds with a wheel beyond an edge line.
    pub edge_time_s: f64,
    /// Mean distance from the centerline, m.
    pub mean_abs_offset_m: f64,
    /// Top speed.
    pub max_speed_mph: f64,
    /// Simulated seconds.
    pub sim_s: f64,
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// Takeovers by the expert driving along (live evaluations in the TUI; `None` headless).
    #[serde(default)]
    pub interventions: Option<u32>,
}

/// Runs the protocol with the model in `path`, on a pool thread ([`crate::threads::on_pool`]):
/// each frame's render and inference are split over the cores.
pub fn evaluate(path: &Path, config: &EvalConfig) -> anyhow::Result<EvalReport> {
    crate::threads::on_pool(|| evaluate_here(path, config))
}

fn evaluate_here(path: &Path, config: &EvalConfig) -> anyhow::Result<EvalReport> {
    let model = Model::load(path)?;
    let two_heads = model.meta.trained(HeadKind::Throttle);
    let set_speed = match config.set_speed_mph {
        Some(mph) => mph,
        None if two_heads => config.speed_cap_mph,
        None => {
            anyhow::bail!("{} steers only: give --set-speed for its cruise control", path.display())
        }
    };
    let options = RunOptions {
        track: config.track.clone(),
        sim: SimConfig { speed_cap_mph: config.speed_cap_mph, ..SimConfig::default() },
        expert: ExpertConfig::default(),
        laps: config.laps,
        // Raw frames: the model sees each through the JPEG round trip of the rows it reads,
        // which gives the same input as encoding the whole frame, in less time.
        cameras: CameraRequest::CENTER,
        pacing: Pacing::Headless,
    };
    let mut driver = ModelDriver::new(Policy::new(model, set_speed));
    let (mut offsets, mut frames, mut collision_in_lap) = (0.0, 0u64, None);
    let report = run(&options, &mut driver, |frame, _| {
        let Some(truth) = frame.truth else { return ControlFlow::Continue(()) };
        offsets += truth.lateral_offset_m.abs();
        frames += 1;
        if truth.collision {
            // Criterion 1 has failed; the rest of the run would not change the verdict.
            collision_in_lap = Some(truth.lap + 1);
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    });
    if let Some(first) = driver.errors.first() {
        anyhow::bail!("{} frames could not be driven (first: {first})", driver.errors.len());
    }
    let verdict = judge(config.laps, &report.laps, collision_in_lap);
    let summary = LapSummary::of(&report.laps);
    Ok(EvalReport {
        model: path.display().to_string(),
        track: config.track.name.clone(),
        world: (!config.track.world.is_plain()).then(|| config.track.world.clone()),
        laps_requested: config.laps,
        set_speed_mph: (config.set_speed_mph.is_some() || !two_heads).then_some(set_speed),
        speed_cap_mph: config.speed_cap_mph,
        alt_s: summary.alt_s,
        edge_excursions: summary.edge_excursions,
        edge_excursions_per_lap: summary.edge_excursions_per_lap,
        edge_time_s: summary.edge_time_s,
        mean_abs_offset_m: if frames > 0 { offsets / frames as f64 } else { 0.0 },
        max_speed_mph: report.max_speed_mph,
        sim_s: report.sim_s,
        wall_s: report.wall_s,
        interventions: None,
        laps: report.laps,
        incidents: report.incidents,
        verdict,
    })
}
