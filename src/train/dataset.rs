//! The training set: frames from one or more sessions through their effective view (deleted
//! frames out, relabels in), the left and right cameras with a steering correction, optional
//! Gaussian smoothing of the label sequence, and a validation split that holds out whole
//! stretches of driving, so that validation frames are not near-copies of training frames
//! taken a tenth of a second apart.
//!
//! Frames the model drove (`autonomous` in the sidecar) carry the model's command, not the
//! expert's, and are left out; intervention frames carry the expert's and stay in. Every image
//! is decoded and preprocessed once, into memory (38.4 kB each), so epochs after the first never
//! touch a JPEG.

use std::path::PathBuf;

use crate::model::preprocess::{Input, PreprocessSpec, Preprocessor};
use crate::recording::view::smoothed;
use crate::recording::{ControlMode, Session, Smoothing};
use crate::sim::rng::SplitMix64;

/// How to build the set.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetConfig {
    /// Use the left and right cameras too (when recorded).
    pub side_cameras: bool,
    /// Steering added for the left camera and subtracted for the right (steer back to center).
    pub side_correction: f64,
    /// Gaussian smoothing of each session's label sequence, sigma in frames (off when `None`).
    pub smooth_sigma: Option<f64>,
    /// Share of stretches held out for validation.
    pub val_fraction: f64,
    /// Frames per stretch (10 s at 10 Hz).
    pub stretch_frames: usize,
    /// Seed of the split.
    pub seed: u64,
    /// Train on the start of each session only (the first laps an expert drove).
    pub limit: Option<Limit>,
}

/// How much of the start of each session to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Limit {
    /// Frames recorded before the session's N-th lap was completed (the sidecar's `lap`
    /// column counts completed laps; a Udacity folder without one has no laps and is used
    /// whole).
    Laps(u32),
    /// The first N frames of the recording, deleted ones included (so the budget is what
    /// was driven, and an edit does not pull later frames in).
    Frames(usize),
}

impl Limit {
    /// Whether frame `index` of a session, with its sidecar lap count, is inside the limit.
    fn admits(self, index: usize, lap: Option<u32>) -> bool {
        match self {
            Self::Laps(n) => lap.is_none_or(|lap| lap < n),
            Self::Frames(n) => index < n,
        }
    }
}

impl DatasetConfig {
    /// The settings that change what the set holds, by name, as a model file records them.
    pub fn settings(&self) -> Vec<(String, String)> {
        let side = if self.side_cameras { self.side_correction.to_string() } else { "off".into() };
        let smooth = self.smooth_sigma.map_or_else(|| "off".into(), |s| s.to_string());
        let limit = match self.limit {
            Some(Limit::Laps(n)) => format!("{n} laps"),
            Some(Limit::Frames(n)) => format!("{n} frames"),
            None => "all".into(),
        };
        [
            ("side_correction", side),
            ("smooth_sigma_frames", smooth),
            ("val_fraction", self.val_fraction.to_string()),
            ("limit", limit),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .collect()
    }
}

impl Default for DatasetConfig {
    fn default() -> Self {
        Self {
            side_cameras: true,
            side_correction: 0.2,
            smooth_sigma: None,
            val_fraction: 0.2,
            stretch_frames: 100,
            seed: 1,
            limit: None,
        }
    }
}

/// One training example.
#[derive(Debug, Clone)]
pub struct Sample {
    /// The preprocessed image.
    pub input: Input,
    /// Steering label, -1..1.
    pub steering: f32,
    /// Throttle label, 0..1.
    pub throttle: f32,
    /// Session index and frame index, for messages and tests.
    pub origin: (usize, usize),
    /// 0 center, 1 left, 2 right.
    pub camera: usize,
}

/// Where a session's frames went.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SessionUse {
    /// The folder.
    pub path: PathBuf,
    /// The edit revision read.
    pub revision: u64,
    /// Frames used (any camera).
    pub frames: usize,
    /// Its 10-second stretches, and which of them were held out for validation.
    #[serde(default)]
    pub split: Split,
}

/// Which stretches of one session were held out.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Split {
    /// Stretches in the part of the session used.
    pub stretches: usize,
    /// The held-out ones, by index (stretch `k` is frames `k * stretch_frames ..`).
    pub held_out: Vec<usize>,
}

/// The training and validation samples.
#[derive(Debug, Clone, Default)]
pub struct Dataset {
    /// Training samples.
    pub train: Vec<Sample>,
    /// Validation samples (center camera only: that is what drives).
    pub val: Vec<Sample>,
    /// Per session: revision and frames used.
    pub sessions: Vec<SessionUse>,
    /// Images that could not be read, with the reason.
    pub skipped: Vec<String>,
    /// How the set was built (recorded in the model file with the training settings).
    pub config: DatasetConfig,
    /// The frames' size and crop (a new model records it).
    pub spec: PreprocessSpec,
}

/// Which of a session's stretches are held out: exactly `round(n * fraction)` of the `n` (at
/// least one when there are two or more and a fraction is asked for, and never all), spread
/// evenly over the stretches ranked by how hard they steer (`turning`: each stretch's mean
/// absolute steering label), from a seeded offset. So the held-out set holds turns and
/// straights in the proportion the session drives them; one random draw per stretch could
/// hold out a single stretch of a straight and let its easy loss choose the "best" epoch.
fn held_out_stretches(turning: &[f64], session: usize, config: &DatasetConfig) -> Vec<bool> {
    let n = turning.len();
    let mut out = vec![false; n];
    if n < 2 || config.val_fraction <= 0.0 {
        return out;
    }
    let k = ((n as f64 * config.val_fraction).round() as usize).clamp(1, n - 1);
    let mut ranked: Vec<usize> = (0..n).collect();
    ranked.sort_by(|a, b| turning[*a].total_cmp(&turning[*b]).then(a.cmp(b)));
    let offset = SplitMix64::new(config.seed ^ ((session as u64) << 32)).next_f64();
    let stride = n as f64 / k as f64;
    for j in 0..k {
        out[ranked[(((j as f64 + offset) * stride) as usize).min(n - 1)]] = true;
    }
    out
}

impl Dataset {
    /// Builds the set from opened sessions.
    pub fn build(sessions: &[Session], config: &DatasetConfig, spec: PreprocessSpec) -> Self {
        let mut out = Self { config: config.clone(), spec, ..Self::default() };
        let mut pre = Preprocessor::new(spec);
        for (s_index, session) in sessions.iter().enumerate() {
            let view = session.effective();
            let mut steering: Vec<f64> = view.frames.iter().map(|f| f.steering).collect();
            let mut throttle: Vec<f64> = view.frames.iter().map(|f| f.throttle).collect();
            if let Some(sigma) = config.smooth_sigma {
                steering = smoothed(&steering, Smoothing::Gaussian { sigma });
                throttle = smoothed(&throttle, Smoothing::Gaussian { sigma });
            }
            let admitted = |i: usize| {
                let lap = session.frames[i].record.as_ref().and_then(|r| r.lap);
                config.limit.is_none_or(|limit| limit.admits(i, lap))
            };
            let span = (0..view.frames.len()).take_while(|&i| admitted(i)).count();
            let stretch = config.stretch_frames.max(1);
            let turning: Vec<f64> = steering[..span]
                .chunks(stretch)
                .map(|c| c.iter().map(|s| s.abs()).sum::<f64>() / c.len() as f64)
                .collect();
            let held_out = held_out_stretches(&turning, s_index, config);
            let mut used = 0;
            for edited in view.kept() {
                let i = edited.index;
                if i >= span {
                    break;
                }
                let frame = &session.frames[i];
                let autonomous =
                    frame.record.as_ref().is_some_and(|r| r.control == ControlMode::Autonomous);
                if autonomous || !frame.complete() {
                    continue;
                }
                let is_val = held_out[i / stretch];
                let cameras: &[(usize, f64)] = if config.side_cameras && !is_val {
                    &[(0, 0.0), (1, 1.0), (2, -1.0)]
                } else {
                    &[(0, 0.0)]
                };
                for &(camera, side) in cameras {
                    let Some(image) = &frame.images[camera] else { continue };
                    let input = match std::fs::read(&image.path)
                        .map_err(|e| e.to_string())
                        .and_then(|b| pre.jpeg(&b).map_err(|e| e.to_string()))
                    {
                        Ok(input) => input,
                        Err(e) => {
                            out.skipped.push(format!("{}: {e}", image.path.display()));
                            continue;
                        }
                    };
                    let sample = Sample {
                        input,
                        steering: (steering[i] + side * config.side_correction).clamp(-1.0, 1.0)
                            as f32,
                        throttle: throttle[i].clamp(0.0, 1.0) as f32,
                        origin: (s_index, i),
                        camera,
                    };
                    if is_val { out.val.push(sample) } else { out.train.push(sample) }
                }
                used += 1;
            }
            out.sessions.push(SessionUse {
                path: session.dir.clone(),
                revision: view.revision,
                frames: used,
                split: Split {
                    stretches: held_out.len(),
                    held_out: (0..held_out.len()).filter(|k| held_out[*k]).collect(),
                },
            });
        }
        out
    }
}
