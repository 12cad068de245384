//! The sections of a study file (`[data]`, `[conditions]`, `[train]`, `[dagger]`, `[eval]`) and
//! the closed sets their fields name, with the defaults a section falls back to. The whole file
//! and its checks are in [`spec`](super::spec).

use serde::{Deserialize, Serialize};

/// Which of the method's tables to print beside the results.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Compare {
    /// Table III: Track 1, data at 80 mph.
    Table3,
    /// Table IV: Track 2, data at 60 mph.
    Table4,
    /// Nothing beside.
    #[default]
    None,
}

/// Where the scripted expert drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Line {
    /// Lanes, lane changes and edge runs at random (the method's data guidelines).
    #[default]
    Diverse,
    /// The centerline.
    Center,
    /// The left lane.
    Left,
    /// The right lane.
    Right,
}

impl Line {
    /// The name used in files and command lines.
    pub fn name(self) -> &'static str {
        match self {
            Self::Diverse => "diverse",
            Self::Center => "center",
            Self::Left => "left",
            Self::Right => "right",
        }
    }
}

/// Which cameras the recordings keep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Cameras {
    /// Center, left and right.
    #[default]
    All,
    /// The center camera only.
    Center,
}

/// Which epoch's weights a model of the study keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Judge {
    /// The epoch with the lowest validation loss.
    Best,
    /// The final epoch.
    Last,
}

impl Judge {
    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Best => "best",
            Self::Last => "last",
        }
    }
}

/// The stages a study trains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StudyStage {
    /// Backbone and steering head; the cruise control holds the set speed.
    #[default]
    Steering,
    /// Steering, then the throttle head on the frozen backbone.
    Both,
}

/// `[data]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataSpec {
    /// One training speed, mph.
    #[serde(default)]
    pub speed_mph: Option<f64>,
    /// Several training speeds, mph.
    #[serde(default)]
    pub speeds_mph: Vec<f64>,
    /// The expert's line.
    #[serde(default)]
    pub line: Line,
    /// The recorded cameras.
    #[serde(default)]
    pub cameras: Cameras,
}

/// `[conditions]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ConditionSpec {
    /// Lap counts.
    #[serde(default)]
    pub laps: Vec<u32>,
    /// Frame budgets.
    #[serde(default)]
    pub frames: Vec<usize>,
}

fn default_epochs() -> u32 {
    10
}
fn default_batch() -> usize {
    100
}
fn default_lr() -> f64 {
    1e-4
}
fn yes() -> bool {
    true
}
fn default_side_correction() -> f64 {
    0.2
}
fn default_val_fraction() -> f64 {
    0.2
}
fn default_judge() -> Vec<Judge> {
    vec![Judge::Best, Judge::Last]
}
fn default_eval_laps() -> u32 {
    5
}

fn one() -> u32 {
    1
}
fn default_takeover_offset() -> f64 {
    1.0
}

/// `[dagger]`: the DAgger arm (expert laps, then rounds in which the latest model drives with
/// the scripted expert riding along and labelling every frame) against the expert arm (more
/// expert laps, as many frames as the DAgger arm has at each round).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DaggerSpec {
    /// Expert laps both arms start from.
    #[serde(default = "one")]
    pub expert_laps: u32,
    /// Ride-along rounds.
    pub iterations: u32,
    /// Laps driven per round.
    #[serde(default = "one")]
    pub ride_along_laps: u32,
    /// The probability that the expert's command is executed on a frame it has not taken.
    #[serde(default)]
    pub beta: f64,
    /// The expert takes over this far from its line, metres.
    #[serde(default = "default_takeover_offset")]
    pub takeover_offset: f64,
}

impl TrainSpec {
    /// Epochs over all stages: steering, then throttle when both are trained.
    pub fn epochs_total(&self) -> u32 {
        match self.stage {
            StudyStage::Steering => self.epochs,
            StudyStage::Both => 2 * self.epochs,
        }
    }
}

/// `[train]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainSpec {
    /// Stages.
    #[serde(default)]
    pub stage: StudyStage,
    /// Epochs per stage.
    #[serde(default = "default_epochs")]
    pub epochs: u32,
    /// Batch size.
    #[serde(default = "default_batch")]
    pub batch: usize,
    /// Adam's learning rate.
    #[serde(default = "default_lr")]
    pub lr: f64,
    /// Augmentation on.
    #[serde(default = "yes")]
    pub augment: bool,
    /// The horizontal flip on (with augmentation).
    #[serde(default = "yes")]
    pub flip: bool,
    /// Steering correction of the side cameras.
    #[serde(default = "default_side_correction")]
    pub side_correction: f64,
    /// Gaussian label smoothing, sigma in frames (0: off).
    #[serde(default)]
    pub smooth_sigma: f64,
    /// Share of stretches held out.
    #[serde(default = "default_val_fraction")]
    pub val_fraction: f64,
    /// The epochs judged on the track; the tables report the first.
    #[serde(default = "default_judge")]
    pub judge: Vec<Judge>,
}

/// `[eval]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalSpec {
    /// Laps of the protocol.
    #[serde(default = "default_eval_laps")]
    pub laps: u32,
    /// The sweep's set speeds, mph.
    pub speeds_mph: Vec<f64>,
    /// Leave out sweep speeds above the condition's training speed.
    #[serde(default = "yes")]
    pub up_to_training_speed: bool,
}
