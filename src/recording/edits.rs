//! Review edits: frame ranges, the labels an edit changes, and each kind of edit with its
//! validation. They are journalled by [`super::journal`]; the journal's format:
//!
//! ```text
//! {"rev":1,"at":"2026-12-13T10:00:00.000Z","edit":{"op":"delete","range":{"start":120,"end":180}}}
//! {"rev":2,"at":"2026-12-13T10:00:05.000Z","edit":{"op":"scale","range":{"start":0,"end":50},"labels":"steering","factor":0.8}}
//! {"rev":3,"at":"2026-12-13T10:00:09.000Z","undo":2}
//! {"rev":4,"at":"2026-12-13T10:00:12.000Z","redo":2}
//! ```
//!
//! Every line is a new revision. Undo and redo are entries too, so both survive restarts and
//! the revision number alone identifies an effective view (training records it). The data
//! files are never touched; [`super::view::EffectiveView`] applies the journal on read.

use serde::{Deserialize, Serialize};

use super::RecordingError;

/// Frames `start..end` (end excluded), by index into the session's frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameRange {
    /// First frame.
    pub start: usize,
    /// One past the last frame.
    pub end: usize,
}

impl FrameRange {
    /// `start..end`.
    pub fn new(start: usize, end: usize) -> Self {
        Self { start, end }
    }

    /// Number of frames.
    pub fn len(self) -> usize {
        self.end.saturating_sub(self.start)
    }

    /// True when the range holds no frame.
    pub fn is_empty(self) -> bool {
        self.len() == 0
    }

    /// The indices.
    pub fn iter(self) -> std::ops::Range<usize> {
        self.start..self.end
    }
}

/// Which labels a relabel edit changes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Labels {
    /// Steering only.
    Steering,
    /// Throttle only.
    Throttle,
    /// Steering and throttle.
    Both,
}

impl Labels {
    /// Whether steering is included.
    pub fn steering(self) -> bool {
        matches!(self, Self::Steering | Self::Both)
    }

    /// Whether throttle is included.
    pub fn throttle(self) -> bool {
        matches!(self, Self::Throttle | Self::Both)
    }
}

impl std::fmt::Display for Labels {
    /// "steering", "throttle", "steering+throttle".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Steering => "steering",
            Self::Throttle => "throttle",
            Self::Both => "steering+throttle",
        })
    }
}

/// How to smooth labels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Smoothing {
    /// Centered moving average over `window` frames.
    MovingAverage {
        /// Frames in the window (at least 1).
        window: usize,
    },
    /// Gaussian kernel, `sigma` in frames, truncated at 3 sigma.
    Gaussian {
        /// Standard deviation in frames.
        sigma: f64,
    },
}

/// One review edit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case")]
pub enum Edit {
    /// Remove frames from the effective view.
    Delete {
        /// Frames.
        range: FrameRange,
    },
    /// Bring deleted frames back.
    Restore {
        /// Frames.
        range: FrameRange,
    },
    /// Set labels to a value.
    Set {
        /// Frames.
        range: FrameRange,
        /// Labels changed.
        labels: Labels,
        /// The value.
        value: f64,
    },
    /// Multiply labels.
    Scale {
        /// Frames.
        range: FrameRange,
        /// Labels changed.
        labels: Labels,
        /// The factor.
        factor: f64,
    },
    /// Add to labels.
    Offset {
        /// Frames.
        range: FrameRange,
        /// Labels changed.
        labels: Labels,
        /// The amount.
        delta: f64,
    },
    /// Smooth labels; neighbours outside the range feed the kernel, only the range changes.
    Smooth {
        /// Frames.
        range: FrameRange,
        /// Labels changed.
        labels: Labels,
        /// The kernel.
        smoothing: Smoothing,
    },
    /// Replace labels by a straight line between the first and the last frame of the range.
    Interpolate {
        /// Frames.
        range: FrameRange,
        /// Labels changed.
        labels: Labels,
    },
    /// Move labels in time: frame `i` takes the label of frame `i + frames` (a positive shift
    /// undoes the expert's reaction lag). Frames past either end take the end's label.
    Shift {
        /// Frames.
        range: FrameRange,
        /// Labels changed.
        labels: Labels,
        /// The shift in frames.
        frames: i64,
    },
    /// Attach a tag to frames.
    Tag {
        /// Frames.
        range: FrameRange,
        /// The tag.
        tag: String,
    },
    /// Remove a tag from frames.
    Untag {
        /// Frames.
        range: FrameRange,
        /// The tag.
        tag: String,
    },
    /// New labels recorded live over the range (review's overdub: the expert re-drives a
    /// corner); one value per frame for each label given.
    Overdub {
        /// Frames.
        range: FrameRange,
        /// New steering labels, one per frame of the range.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        steering: Option<Vec<f64>>,
        /// New throttle labels, one per frame of the range.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        throttle: Option<Vec<f64>>,
    },
}

impl Edit {
    /// The frames the edit touches.
    pub fn range(&self) -> FrameRange {
        match self {
            Self::Delete { range }
            | Self::Restore { range }
            | Self::Set { range, .. }
            | Self::Scale { range, .. }
            | Self::Offset { range, .. }
            | Self::Smooth { range, .. }
            | Self::Interpolate { range, .. }
            | Self::Shift { range, .. }
            | Self::Tag { range, .. }
            | Self::Untag { range, .. }
            | Self::Overdub { range, .. } => *range,
        }
    }

    /// Checks the edit against a session of `frames` frames.
    pub fn validate(&self, frames: usize) -> Result<(), RecordingError> {
        // The widest smoothing window, bounded as the Gaussian's sigma is: wider ones only
        // flatten a session to its mean, and the kernel is built in memory.
        const MAX_WINDOW: usize = 6000;
        let bad = |m: String| Err(RecordingError::BadEdit(m));
        let r = self.range();
        if r.is_empty() {
            return bad(format!("the range {}..{} is empty", r.start, r.end));
        }
        if r.end > frames {
            return bad(format!(
                "the range {}..{} ends past the last frame ({frames})",
                r.start, r.end
            ));
        }
        let finite = |name: &str, v: f64| {
            if v.is_finite() { Ok(()) } else { bad(format!("{name} must be a finite number")) }
        };
        match self {
            Self::Set { value, .. } => finite("value", *value),
            Self::Scale { factor, .. } => finite("factor", *factor),
            Self::Offset { delta, .. } => finite("delta", *delta),
            Self::Smooth { smoothing: Smoothing::MovingAverage { window }, .. }
                if *window == 0 || *window > MAX_WINDOW =>
            {
                bad(format!("the moving-average window {window} must be 1 to {MAX_WINDOW} frames"))
            }
            Self::Smooth { smoothing: Smoothing::Gaussian { sigma }, .. }
                if !(sigma.is_finite() && *sigma > 0.0 && *sigma <= 1000.0) =>
            {
                bad(format!("sigma {sigma} must be above 0 and at most 1000 frames"))
            }
            Self::Shift { frames: n, .. } if n.unsigned_abs() as usize >= frames.max(1) => {
                bad(format!("a shift of {n} frames is longer than the session"))
            }
            Self::Tag { tag, .. } | Self::Untag { tag, .. } if tag.trim().is_empty() => {
                bad("a tag needs a name".into())
            }
            Self::Overdub { steering, throttle, .. } => {
                if steering.is_none() && throttle.is_none() {
                    return bad("an overdub needs steering or throttle values".into());
                }
                for (name, values) in [("steering", steering), ("throttle", throttle)] {
                    if let Some(v) = values {
                        if v.len() != r.len() {
                            return bad(format!(
                                "{} {name} values for {} frames",
                                v.len(),
                                r.len()
                            ));
                        }
                        if let Some(bad_value) = v.iter().find(|x| !x.is_finite()) {
                            return bad(format!("{name} value {bad_value} is not a finite number"));
                        }
                    }
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }
}

impl std::fmt::Display for Edit {
    /// One line: "delete 100..120", "set 0.1 on 5..9".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let r = self.range();
        let span = format!("{}..{}", r.start, r.end);
        match self {
            Self::Delete { .. } => write!(f, "delete {span}"),
            Self::Restore { .. } => write!(f, "restore {span}"),
            Self::Set { value, .. } => write!(f, "set {value} on {span}"),
            Self::Scale { factor, .. } => write!(f, "scale x{factor} on {span}"),
            Self::Offset { delta, .. } => write!(f, "offset {delta:+} on {span}"),
            Self::Smooth { .. } => write!(f, "smooth {span}"),
            Self::Interpolate { .. } => write!(f, "interpolate {span}"),
            Self::Shift { frames, .. } => write!(f, "shift {frames:+} on {span}"),
            Self::Tag { tag, .. } => write!(f, "tag {tag} on {span}"),
            Self::Untag { tag, .. } => write!(f, "untag {tag} on {span}"),
            Self::Overdub { .. } => write!(f, "overdub {span}"),
        }
    }
}
