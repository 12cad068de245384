//! A study expanded into cells, each keyed by the settings that produce it.
//!
//! A cell is one condition (an amount of data at one training speed) and one seed. Its three
//! steps each have a key, a stable hash of exactly the settings that change their output:
//! - the recording's key: track, training speed, line, cameras, seed. Not the lap count: the
//!   simulator and the expert are deterministic, so the first 5 laps of a 10-lap recording are
//!   the 5 laps a 5-lap recording drives, and every cell of that data trains on a prefix of one
//!   recording, as when an expert keeps driving;
//! - the training key: the recording's key, the amount (`laps` or `frames`) and the recipe;
//! - the sweep key: the training key, the protocol's laps and the speeds.
//!
//! So a changed epoch count retrains and re-sweeps every cell but records nothing again, and a
//! changed sweep re-sweeps only. Folders are named by keys, so a finished step is found by its
//! name and never redone.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::spec::{Cameras, DaggerSpec, Judge, Line, Study, TrainSpec};

/// How much of a recording a condition trains on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Amount {
    /// The first N laps.
    Laps(u32),
    /// The first N frames.
    Frames(usize),
    /// The DAgger arm after `round` rounds: the first `expert_laps` expert laps and the
    /// ride-along laps of rounds 1 to `round` (each driven by the previous round's model).
    Dagger {
        /// Expert laps.
        expert_laps: u32,
        /// Rounds so far (0: the expert laps alone).
        round: u32,
    },
    /// The expert arm: the expert drive cut to the frames the DAgger arm had after `round`
    /// rounds.
    ExpertMatching {
        /// The DAgger round whose frames it matches.
        round: u32,
    },
}

impl Amount {
    /// `5 laps`, `3000 frames`.
    pub fn label(self) -> String {
        match self {
            Self::Laps(1) => "1 lap".into(),
            Self::Laps(n) => format!("{n} laps"),
            Self::Frames(n) => format!("{n} frames"),
            Self::Dagger { expert_laps, round } => {
                format!("DAgger: {} + {round} rounds", Self::Laps(expert_laps).label())
            }
            Self::ExpertMatching { round } => format!("expert, frames of DAgger round {round}"),
        }
    }

    /// The arm it belongs to in plots: DAgger, or expert data alone.
    pub fn arm(self) -> &'static str {
        match self {
            Self::Dagger { .. } => "DAgger",
            _ => "expert",
        }
    }

    fn slug(self) -> String {
        match self {
            Self::Laps(n) => format!("{n}laps"),
            Self::Frames(n) => format!("{n}frames"),
            Self::Dagger { expert_laps, round } => format!("dagger{expert_laps}-round{round}"),
            Self::ExpertMatching { round } => format!("expert-round{round}"),
        }
    }
}

/// What a recording is: the settings its key hashes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DataKey {
    /// Track name or file.
    pub track: String,
    /// The world, when the study names one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub world: Option<String>,
    /// The expert's cruise speed.
    pub speed_mph: f64,
    /// Its line.
    pub line: Line,
    /// Cameras kept.
    pub cameras: Cameras,
    /// The expert's seed.
    pub seed: u64,
}

/// One cell of the plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cell {
    /// Its index in the plan (a Slurm array task id).
    pub id: usize,
    /// The training speed.
    pub speed_mph: f64,
    /// The amount of data.
    pub amount: Amount,
    /// The seed.
    pub seed: u64,
    /// The recording it trains on.
    pub data: DataKey,
    /// The recording's key.
    pub data_key: String,
    /// The training key.
    pub train_key: String,
    /// The sweep key.
    pub sweep_key: String,
    /// The sweep's speeds for this cell.
    pub sweep_mph: Vec<f64>,
    /// Laps the recording needs for this cell.
    pub record_laps: u32,
}

impl Cell {
    /// The condition's name in tables: `80 mph, 5 laps`.
    pub fn condition(&self) -> String {
        format!("{} mph, {}", fmt_mph(self.speed_mph), self.amount.label())
    }

    /// The recording's folder under the study.
    pub fn data_dir(&self, study: &Path) -> PathBuf {
        study.join("data").join(format!(
            "{}-{}mph-{}-seed{}-{}",
            slug(&self.data.track),
            fmt_mph(self.speed_mph),
            self.data.line.name(),
            self.seed,
            &self.data_key[..10]
        ))
    }

    /// The cell's folder under the study.
    pub fn dir(&self, study: &Path) -> PathBuf {
        study.join("cells").join(format!(
            "{}mph-{}-seed{}-{}",
            fmt_mph(self.speed_mph),
            self.amount.slug(),
            self.seed,
            &self.train_key[..10]
        ))
    }

    /// The model file that keeps `judge`'s epoch.
    pub fn model(&self, study: &Path, judge: Judge) -> PathBuf {
        self.dir(study).join(format!("model-{}.safetensors", judge.name()))
    }

    /// The finished training's report.
    pub fn train_done(&self, study: &Path) -> PathBuf {
        self.dir(study).join("train.json")
    }

    /// The ride-along session a DAgger round's model drove (the next round's new data).
    pub fn ride_along_dir(&self, study: &Path) -> PathBuf {
        self.dir(study).join("ride-along")
    }

    /// The finished sweep of `judge`'s model.
    pub fn sweep_done(&self, study: &Path, judge: Judge) -> PathBuf {
        self.dir(study).join(format!("sweep-{}-{}.json", judge.name(), &self.sweep_key[..10]))
    }
}

/// A speed as written in names and tables: `80`, `27.5`.
pub fn fmt_mph(mph: f64) -> String {
    if mph.fract() == 0.0 { format!("{mph:.0}") } else { format!("{mph}") }
}

fn slug(track: &str) -> String {
    let stem = Path::new(track).file_stem().map_or_else(|| track.into(), |s| s.to_string_lossy());
    stem.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '-' }).collect()
}

/// 64-bit FNV-1a of the value's JSON, as 16 hex digits: stable across runs, platforms and
/// versions of pitwall (unlike std's hasher), so a study folder can be resumed by any build.
pub fn key_of(value: &impl Serialize) -> String {
    let json = serde_json::to_string(value).unwrap_or_default();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in json.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[derive(Serialize)]
struct TrainKey<'a> {
    data: &'a str,
    amount: Amount,
    recipe: &'a TrainSpec,
    seed: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    dagger: Option<&'a DaggerSpec>,
}

#[derive(Serialize)]
struct SweepKey<'a> {
    train: &'a str,
    laps: u32,
    speeds_mph: &'a [f64],
}

/// Frames a lap takes at `mph` on a track `length_m` long, at 10 Hz.
fn frames_per_lap(length_m: f64, mph: f64) -> f64 {
    length_m / (mph * crate::sim::car::MPS_PER_MPH) * 10.0
}

/// The amounts of a study, in plan order: lap counts, frame budgets, then the DAgger arm's
/// rounds and the expert arm matching each round after the first.
fn amounts(study: &Study) -> Vec<Amount> {
    let mut out: Vec<Amount> = study.conditions.laps.iter().map(|&n| Amount::Laps(n)).collect();
    out.extend(study.conditions.frames.iter().map(|&n| Amount::Frames(n)));
    if let Some(d) = &study.dagger {
        out.extend(
            (0..=d.iterations).map(|round| Amount::Dagger { expert_laps: d.expert_laps, round }),
        );
        out.extend((1..=d.iterations).map(|round| Amount::ExpertMatching { round }));
    }
    out
}

/// Expands a study into its cells: for each seed, training speed and amount, one cell.
/// `track_length_m` sizes the recordings that frame budgets need.
pub fn cells(study: &Study, track_length_m: f64) -> Vec<Cell> {
    let mut out = Vec::new();
    let recipe = TrainSpec { judge: Vec::new(), ..study.train.clone() };
    for &seed in &study.seeds {
        for speed in study.speeds() {
            for amount in amounts(study) {
                let data = DataKey {
                    track: study.track.clone(),
                    world: study.world.clone(),
                    speed_mph: speed,
                    line: study.data.line,
                    cameras: study.data.cameras,
                    seed,
                };
                let data_key = key_of(&data);
                let dagger = match amount {
                    Amount::Dagger { .. } | Amount::ExpertMatching { .. } => study.dagger.as_ref(),
                    Amount::Laps(_) | Amount::Frames(_) => None,
                };
                let train_key =
                    key_of(&TrainKey { data: &data_key, amount, recipe: &recipe, seed, dagger });
                let sweep_mph: Vec<f64> = study
                    .eval
                    .speeds_mph
                    .iter()
                    .copied()
                    .filter(|s| !study.eval.up_to_training_speed || *s <= speed)
                    .collect();
                let sweep_key = key_of(&SweepKey {
                    train: &train_key,
                    laps: study.eval.laps,
                    speeds_mph: &sweep_mph,
                });
                let record_laps = match (amount, &study.dagger) {
                    (Amount::Laps(n), _) => n,
                    // One lap more than the budget's estimate: the first lap starts from rest.
                    (Amount::Frames(n), _) => {
                        (n as f64 / frames_per_lap(track_length_m, speed)).ceil() as u32 + 1
                    }
                    // The expert arm matches the DAgger arm's frames with more expert laps.
                    (Amount::Dagger { .. } | Amount::ExpertMatching { .. }, Some(d)) => {
                        d.expert_laps + d.iterations * d.ride_along_laps + 1
                    }
                    (Amount::Dagger { expert_laps, .. }, None) => expert_laps,
                    (Amount::ExpertMatching { round }, None) => round + 1,
                };
                out.push(Cell {
                    id: out.len(),
                    speed_mph: speed,
                    amount,
                    seed,
                    data,
                    data_key,
                    train_key,
                    sweep_key,
                    sweep_mph,
                    record_laps,
                });
            }
        }
    }
    // Every cell on one recording records the most laps any of them needs, so the first cell
    // to run records enough for all.
    let most: Vec<u32> = out
        .iter()
        .map(|c| {
            out.iter()
                .filter(|o| o.data_key == c.data_key)
                .map(|o| o.record_laps)
                .max()
                .unwrap_or(1)
        })
        .collect();
    for (cell, laps) in out.iter_mut().zip(most) {
        cell.record_laps = laps;
    }
    out
}
