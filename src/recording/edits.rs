//! The edit journal, `edits.jsonl`: review edits as an append-only list of JSON lines.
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

use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{EDITS, RecordingError, clock};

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
            | Self::Untag { range, .. } => *range,
        }
    }

    /// Checks the edit against a session of `frames` frames.
    pub fn validate(&self, frames: usize) -> Result<(), RecordingError> {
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
            Self::Smooth { smoothing: Smoothing::MovingAverage { window }, .. } if *window == 0 => {
                bad("the moving-average window must be at least 1 frame".into())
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
            _ => Ok(()),
        }
    }
}

/// What one journal line does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Change {
    /// An edit.
    Edit(Edit),
    /// Undoes the edit of this revision.
    Undo(u64),
    /// Re-applies the edit of this revision.
    Redo(u64),
}

/// One journal line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// The revision this line produces.
    pub rev: u64,
    /// When it was made, RFC 3339 UTC.
    pub at: String,
    /// What it does.
    #[serde(flatten)]
    pub change: Change,
}

/// The journal of one session, replayed.
#[derive(Debug, Clone, Default)]
pub struct Journal {
    path: PathBuf,
    entries: Vec<Entry>,
    /// Revisions of the edits in effect, oldest first.
    applied: Vec<u64>,
    /// Revisions of undone edits, the next to redo last.
    undone: Vec<u64>,
    /// A torn last line was found; it is cut off before the next append.
    torn_at: Option<u64>,
}

impl Journal {
    /// Reads `edits.jsonl` in `dir` (an absent file is an empty journal). A torn last line is
    /// dropped with a warning; any other bad line is an error naming it, because silently
    /// skipping an edit would change the labels the user made.
    pub fn load(dir: &Path, warnings: &mut Vec<String>) -> Result<Self, RecordingError> {
        let path = dir.join(EDITS);
        let mut journal = Self { path: path.clone(), ..Self::default() };
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(journal),
            Err(source) => return Err(RecordingError::Io { path, source }),
        };
        let complete = text.rfind('\n').map_or(0, |i| i + 1);
        if complete < text.len() {
            let line = text[..complete].lines().count() + 1;
            warnings.push(format!("{EDITS} line {line}: incomplete last line dropped"));
            journal.torn_at = Some(complete as u64);
        }
        for (i, line) in text[..complete].lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let invalid = |message: String| RecordingError::Invalid {
                path: path.clone(),
                message: format!("line {}: {message}", i + 1),
            };
            let entry: Entry = serde_json::from_str(line).map_err(|e| invalid(e.to_string()))?;
            journal.replay(entry).map_err(invalid)?;
        }
        Ok(journal)
    }

    fn replay(&mut self, entry: Entry) -> Result<(), String> {
        if entry.rev <= self.revision() {
            return Err(format!("revision {} does not follow {}", entry.rev, self.revision()));
        }
        match &entry.change {
            Change::Edit(_) => {
                self.applied.push(entry.rev);
                self.undone.clear();
            }
            Change::Undo(rev) => {
                if self.applied.last() != Some(rev) {
                    return Err(format!("undo of revision {rev}, which is not the last edit"));
                }
                self.undone.extend(self.applied.pop());
            }
            Change::Redo(rev) => {
                if self.undone.last() != Some(rev) {
                    return Err(format!("redo of revision {rev}, which is not the last undo"));
                }
                self.applied.extend(self.undone.pop());
            }
        }
        self.entries.push(entry);
        Ok(())
    }

    /// The current revision: 0 before any edit.
    pub fn revision(&self) -> u64 {
        self.entries.last().map_or(0, |e| e.rev)
    }

    /// Every line, in order.
    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }

    /// The edits in effect, in the order they apply.
    pub fn applied(&self) -> impl Iterator<Item = &Edit> {
        self.applied.iter().filter_map(|rev| match &self.entry(*rev)?.change {
            Change::Edit(e) => Some(e),
            _ => None,
        })
    }

    fn entry(&self, rev: u64) -> Option<&Entry> {
        let i = self.entries.binary_search_by_key(&rev, |e| e.rev).ok()?;
        self.entries.get(i)
    }

    /// The edit that undo would take back.
    pub fn undoable(&self) -> Option<&Edit> {
        self.edit_at(*self.applied.last()?)
    }

    /// The edit that redo would re-apply.
    pub fn redoable(&self) -> Option<&Edit> {
        self.edit_at(*self.undone.last()?)
    }

    fn edit_at(&self, rev: u64) -> Option<&Edit> {
        match &self.entry(rev)?.change {
            Change::Edit(e) => Some(e),
            _ => None,
        }
    }

    /// Appends an edit, already validated against the session; returns the new revision.
    pub fn push(&mut self, edit: Edit) -> Result<u64, RecordingError> {
        self.append(Change::Edit(edit))
    }

    /// Undoes the last edit in effect; `None` when there is nothing to undo.
    pub fn undo(&mut self) -> Result<Option<u64>, RecordingError> {
        match self.applied.last() {
            Some(&rev) => self.append(Change::Undo(rev)).map(Some),
            None => Ok(None),
        }
    }

    /// Re-applies the last undone edit; `None` when there is nothing to redo.
    pub fn redo(&mut self) -> Result<Option<u64>, RecordingError> {
        match self.undone.last() {
            Some(&rev) => self.append(Change::Redo(rev)).map(Some),
            None => Ok(None),
        }
    }

    fn append(&mut self, change: Change) -> Result<u64, RecordingError> {
        let entry = Entry { rev: self.revision() + 1, at: clock::now_rfc3339(), change };
        let mut line = serde_json::to_string(&entry).map_err(|e| RecordingError::Invalid {
            path: self.path.clone(),
            message: e.to_string(),
        })?;
        line.push('\n');
        let io = RecordingError::io(&self.path);
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.path)
            .map_err(RecordingError::io(&self.path))?;
        if let Some(len) = self.torn_at.take() {
            // The fragment never became an edit; cut it so the new line starts cleanly.
            file.set_len(len).map_err(RecordingError::io(&self.path))?;
        }
        // One write of a whole line, synced: an edit is either in the journal or not.
        file.write_all(line.as_bytes()).and_then(|()| file.sync_data()).map_err(io)?;
        let rev = entry.rev;
        self.replay(entry)
            .map_err(|message| RecordingError::Invalid { path: self.path.clone(), message })?;
        Ok(rev)
    }
}
