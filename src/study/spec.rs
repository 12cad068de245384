//! The study file: what a study records, trains and evaluates, read from TOML with every field
//! checked, and the built-in presets (`studies/*.toml`, compiled in).
//!
//! ```toml
//! name = "tiny"                 # a label for the results
//! track = "lake"                # a built-in track or a track file
//! seeds = [1, 2]                # each condition runs once per seed
//! compare = "none"              # the method's table printed beside: table3, table4, none
//!
//! [data]                        # how the scripted expert drives the recorded laps
//! speed_mph = 30                # its cruise speed (one training speed)
//! # speeds_mph = [30, 80]       # or several: one condition per speed and amount
//! line = "diverse"              # diverse, center, left, right
//! cameras = "all"               # all (side cameras with a steering correction) or center
//!
//! [conditions]                  # the amounts of data; a condition is one amount at one speed
//! laps = [1, 2]                 # the first N laps of one continuous recording
//! # frames = [1500, 3000]       # and/or the first N frames (equal budgets across speeds)
//!
//! [train]                       # the recipe (pitwall train's flags of the same names)
//! stage = "steering"            # steering or both
//! epochs = 10
//! batch = 100
//! lr = 0.0001
//! augment = true
//! flip = true
//! side_correction = 0.2
//! smooth_sigma = 0.0            # Gaussian label smoothing in frames; 0 is off
//! val_fraction = 0.2
//! judge = ["best", "last"]      # which epochs' models are evaluated; the tables use the first
//!
//! # [dagger]                    # optional: DAgger against more expert laps, at equal frames
//! # expert_laps = 1             # the expert laps both arms start from
//! # iterations = 2              # rounds: the latest model drives while the expert labels
//! # ride_along_laps = 1         # laps per round (at most expert_laps)
//! # beta = 0.0                  # DAgger's mixing (pitwall record --beta)
//! # takeover_offset = 1.0       # the expert takes over this far from its line, metres
//!
//! [eval]                        # the 5-lap protocol at each speed of the sweep
//! laps = 5
//! speeds_mph = [20, 30]
//! up_to_training_speed = true   # skip sweep speeds above the speed the data was driven at
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

pub use super::sections::{
    Cameras, Compare, ConditionSpec, DaggerSpec, DataSpec, EvalSpec, Judge, Line, StudyStage,
    TrainSpec,
};

/// The built-in presets, by name, with their TOML.
pub const PRESETS: [(&str, &str); 5] = [
    ("table3", include_str!("../../studies/table3.toml")),
    ("table4", include_str!("../../studies/table4.toml")),
    ("table4-realistic", include_str!("../../studies/table4-realistic.toml")),
    ("insight2", include_str!("../../studies/insight2.toml")),
    ("dagger", include_str!("../../studies/dagger.toml")),
];

/// A study file that cannot be used, naming the file and the field.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// The file could not be read.
    #[error("cannot read study file {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not valid TOML, or a field of the wrong type, unknown or missing (the message names it).
    #[error("study file {path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message, with the line and the field.
        message: String,
    },
    /// A field whose value is out of range.
    #[error("study file {path}: `{field}` {problem}")]
    Invalid {
        /// The file.
        path: String,
        /// The field, dotted (`train.epochs`).
        field: &'static str,
        /// What is wrong.
        problem: String,
    },
    /// No preset of that name.
    #[error("no study preset `{0}` (presets: table3, table4, table4-realistic, insight2, dagger)")]
    UnknownPreset(String),
}

impl DaggerSpec {
    fn check(&self, origin: &str) -> Result<(), SpecError> {
        let bad = |field: &'static str, problem: String| SpecError::Invalid {
            path: origin.to_owned(),
            field,
            problem,
        };
        let d = self;
        if d.expert_laps == 0 {
            return Err(bad("dagger.expert_laps", "is 0".into()));
        }
        if d.iterations == 0 || d.iterations > 20 {
            return Err(bad("dagger.iterations", format!("is {}; use 1 to 20", d.iterations)));
        }
        if d.ride_along_laps == 0 || d.ride_along_laps > d.expert_laps {
            return Err(bad(
                "dagger.ride_along_laps",
                format!(
                    "is {}; use 1 to `dagger.expert_laps` ({}): every session is trained \
                     on up to that many laps",
                    d.ride_along_laps, d.expert_laps
                ),
            ));
        }
        if !(0.0..=1.0).contains(&d.beta) {
            return Err(bad("dagger.beta", format!("is {}; it must be in 0..1", d.beta)));
        }
        if !(d.takeover_offset.is_finite() && d.takeover_offset > 0.0) {
            return Err(bad("dagger.takeover_offset", "must be a positive distance".into()));
        }
        Ok(())
    }
}

/// A whole study file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Study {
    /// A label.
    pub name: String,
    /// Track name or file.
    pub track: String,
    /// The world recorded and evaluated in: a preset or a world file (the track's own when
    /// omitted). A randomised world without a seed draws from each cell's seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world: Option<String>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// The method's table to print beside.
    #[serde(default)]
    pub compare: Compare,
    /// Recording.
    pub data: DataSpec,
    /// Amounts of data.
    #[serde(default)]
    pub conditions: ConditionSpec,
    /// The DAgger comparison, when the study makes it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dagger: Option<DaggerSpec>,
    /// Training.
    pub train: TrainSpec,
    /// Evaluation.
    pub eval: EvalSpec,
}

impl Study {
    /// Reads and checks a study file.
    pub fn load(path: &Path) -> Result<Self, SpecError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| SpecError::Read { path: path.display().to_string(), source })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// A built-in preset.
    pub fn preset(name: &str) -> Result<Self, SpecError> {
        let (_, text) = PRESETS
            .iter()
            .find(|(n, _)| *n == name)
            .ok_or_else(|| SpecError::UnknownPreset(name.to_owned()))?;
        Self::parse(text, &format!("preset {name}"))
    }

    /// Parses and checks study TOML; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, SpecError> {
        let study: Self = toml::from_str(text).map_err(|e| SpecError::Parse {
            path: origin.to_owned(),
            message: e.to_string().trim_end().replace('\n', " "),
        })?;
        study.check(origin)?;
        Ok(study)
    }

    /// The training speeds, mph, in the order given.
    pub fn speeds(&self) -> Vec<f64> {
        self.data.speed_mph.into_iter().chain(self.data.speeds_mph.iter().copied()).collect()
    }

    fn check(&self, origin: &str) -> Result<(), SpecError> {
        let bad = |field: &'static str, problem: String| SpecError::Invalid {
            path: origin.to_owned(),
            field,
            problem,
        };
        let mph = |field: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 && v <= 150.0 {
                Ok(())
            } else {
                Err(bad(field, format!("has {v}; a speed is more than 0 and at most 150 mph")))
            }
        };
        if self.name.trim().is_empty() {
            return Err(bad("name", "is empty".into()));
        }
        if self.seeds.is_empty() {
            return Err(bad("seeds", "is empty; give at least one seed".into()));
        }
        if let Some(dup) = first_duplicate(&self.seeds) {
            return Err(bad("seeds", format!("lists {dup} twice")));
        }
        match (self.data.speed_mph, self.data.speeds_mph.is_empty()) {
            (None, true) => return Err(bad("data.speed_mph", "is missing".into())),
            (Some(_), false) => {
                return Err(bad("data.speeds_mph", "and `data.speed_mph` are both given".into()));
            }
            _ => {}
        }
        for &v in &self.speeds() {
            mph("data.speeds_mph", v)?;
        }
        if self.conditions.laps.is_empty()
            && self.conditions.frames.is_empty()
            && self.dagger.is_none()
        {
            return Err(bad(
                "conditions.laps",
                "and `conditions.frames` are both empty, and there is no `[dagger]`".into(),
            ));
        }
        if let Some(d) = &self.dagger {
            d.check(origin)?;
        }
        if self.conditions.laps.contains(&0) {
            return Err(bad("conditions.laps", "has 0; a condition needs at least one lap".into()));
        }
        if self.conditions.frames.iter().any(|f| *f < 100) {
            return Err(bad("conditions.frames", "has a budget under 100 frames".into()));
        }
        if let Some(dup) = first_duplicate(&self.conditions.laps) {
            return Err(bad("conditions.laps", format!("lists {dup} twice")));
        }
        let t = &self.train;
        if t.epochs == 0 {
            return Err(bad("train.epochs", "is 0; train at least one epoch".into()));
        }
        if t.batch == 0 {
            return Err(bad("train.batch", "is 0".into()));
        }
        if !(t.lr.is_finite() && t.lr > 0.0) {
            return Err(bad("train.lr", format!("is {}; it must be a positive number", t.lr)));
        }
        if !(0.0..1.0).contains(&t.val_fraction) {
            return Err(bad(
                "train.val_fraction",
                format!("is {}; it must be in 0..1", t.val_fraction),
            ));
        }
        if !(t.smooth_sigma.is_finite() && (0.0..=50.0).contains(&t.smooth_sigma)) {
            return Err(bad(
                "train.smooth_sigma",
                format!("is {}; use 0 to 50 frames", t.smooth_sigma),
            ));
        }
        if !(t.side_correction.is_finite() && t.side_correction.abs() <= 1.0) {
            return Err(bad("train.side_correction", "must be within -1..1".into()));
        }
        if t.judge.is_empty() {
            return Err(bad("train.judge", "is empty; give best, last or both".into()));
        }
        if first_duplicate(&t.judge).is_some() {
            return Err(bad("train.judge", "lists an epoch twice".into()));
        }
        if self.eval.laps == 0 {
            return Err(bad("eval.laps", "is 0".into()));
        }
        if self.eval.speeds_mph.is_empty() {
            return Err(bad("eval.speeds_mph", "is empty".into()));
        }
        for &v in &self.eval.speeds_mph {
            mph("eval.speeds_mph", v)?;
        }
        Ok(())
    }
}

fn first_duplicate<T: PartialEq + Copy>(items: &[T]) -> Option<T> {
    items.iter().enumerate().find(|(i, x)| items[..*i].contains(x)).map(|(_, x)| *x)
}
