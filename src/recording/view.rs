//! The effective view of a session: its frames with the journal's edits applied. Training,
//! review and export all read this, never the raw rows, so a trim or relabel made in review
//! is what the next model learns from.

use super::edits::{Edit, FrameRange, Labels, Smoothing};
use super::reader::Session;

/// One frame as the edits leave it.
#[derive(Debug, Clone, PartialEq)]
pub struct EffectiveFrame {
    /// Index into [`Session::frames`].
    pub index: usize,
    /// Deleted frames stay in the view (review shows them), but training and export skip them.
    pub deleted: bool,
    /// Steering label, -1..1.
    pub steering: f64,
    /// Throttle label, 0..1.
    pub throttle: f64,
    /// Whether any relabel touched this frame.
    pub relabelled: bool,
    /// Tags, in the order they were attached.
    pub tags: Vec<String>,
}

/// Every frame of a session, edited, at one revision of its journal.
#[derive(Debug, Clone, PartialEq)]
pub struct EffectiveView {
    /// The journal revision this view reflects.
    pub revision: u64,
    /// One entry per session frame, in order.
    pub frames: Vec<EffectiveFrame>,
}

impl EffectiveView {
    /// The session's labels with every edit in effect applied.
    pub fn of(session: &Session) -> Self {
        Self::with_journal(session, &session.journal)
    }

    /// The session's labels with the edits of `journal` applied (review keeps its own journal
    /// while the session index stays shared).
    pub fn with_journal(session: &Session, journal: &super::journal::Journal) -> Self {
        let mut view = Self {
            revision: journal.revision(),
            frames: session
                .frames
                .iter()
                .enumerate()
                .map(|(index, f)| EffectiveFrame {
                    index,
                    // A tub's own deletions (its manifest's `deleted_indexes`) come first.
                    deleted: session.tub.as_ref().is_some_and(|t| t.deleted(index)),
                    steering: f.steering,
                    throttle: f.throttle,
                    relabelled: false,
                    tags: Vec::new(),
                })
                .collect(),
        };
        for edit in journal.applied() {
            view.apply(edit);
        }
        view
    }

    /// Frames not deleted.
    pub fn kept(&self) -> impl Iterator<Item = &EffectiveFrame> {
        self.frames.iter().filter(|f| !f.deleted)
    }

    /// Applies one edit. Ranges past the end are cut to the session (a journal is validated
    /// when written; this keeps a hand-edited one from panicking).
    pub fn apply(&mut self, edit: &Edit) {
        let range = edit.range();
        let range =
            FrameRange::new(range.start.min(self.frames.len()), range.end.min(self.frames.len()));
        // A reversed or empty range (hand-edited) changes nothing rather than slicing backwards.
        if range.is_empty() {
            return;
        }
        match edit {
            Edit::Delete { .. } => {
                self.frames[range.iter()].iter_mut().for_each(|f| f.deleted = true);
            }
            Edit::Restore { .. } => {
                self.frames[range.iter()].iter_mut().for_each(|f| f.deleted = false);
            }
            Edit::Set { labels, value, .. } => self.map(range, *labels, |_, _| *value),
            Edit::Scale { labels, factor, .. } => self.map(range, *labels, |_, v| v * factor),
            Edit::Offset { labels, delta, .. } => self.map(range, *labels, |_, v| v + delta),
            Edit::Smooth { labels, smoothing, .. } => {
                let kernel = kernel(*smoothing, self.frames.len());
                self.relabel_from_column(range, *labels, |column, i| convolve(column, i, &kernel));
            }
            Edit::Interpolate { labels, .. } => {
                self.relabel_from_column(range, *labels, |column, i| {
                    let (a, b) = (column[range.start], column[range.end - 1]);
                    let span = (range.len() - 1).max(1) as f64;
                    a + (b - a) * (i - range.start) as f64 / span
                });
            }
            Edit::Shift { labels, frames, .. } => {
                self.relabel_from_column(range, *labels, |column, i| {
                    let from = (i as i64).saturating_add(*frames).clamp(0, column.len() as i64 - 1);
                    column[from as usize]
                });
            }
            Edit::Tag { tag, .. } => {
                for f in &mut self.frames[range.iter()] {
                    if !f.tags.contains(tag) {
                        f.tags.push(tag.clone());
                    }
                }
            }
            Edit::Untag { tag, .. } => {
                self.frames[range.iter()].iter_mut().for_each(|f| f.tags.retain(|t| t != tag));
            }
            Edit::Overdub { steering, throttle, .. } => {
                for (k, frame) in self.frames[range.iter()].iter_mut().enumerate() {
                    if let Some(v) = steering.as_ref().and_then(|v| v.get(k)) {
                        frame.steering = clamp_steering(*v);
                        frame.relabelled = true;
                    }
                    if let Some(v) = throttle.as_ref().and_then(|v| v.get(k)) {
                        frame.throttle = clamp_throttle(*v);
                        frame.relabelled = true;
                    }
                }
            }
        }
    }

    fn map(&mut self, range: FrameRange, labels: Labels, f: impl Fn(usize, f64) -> f64) {
        for frame in &mut self.frames[range.iter()] {
            if labels.steering() {
                frame.steering = clamp_steering(f(frame.index, frame.steering));
            }
            if labels.throttle() {
                frame.throttle = clamp_throttle(f(frame.index, frame.throttle));
            }
            frame.relabelled = true;
        }
    }

    /// Relabels `range` from a snapshot of the whole label column, so that every new value
    /// is computed from the labels as they were before this edit.
    fn relabel_from_column(
        &mut self,
        range: FrameRange,
        labels: Labels,
        value: impl Fn(&[f64], usize) -> f64,
    ) {
        if range.is_empty() {
            return;
        }
        if labels.steering() {
            let column: Vec<f64> = self.frames.iter().map(|f| f.steering).collect();
            for i in range.iter() {
                self.frames[i].steering = clamp_steering(value(&column, i));
            }
        }
        if labels.throttle() {
            let column: Vec<f64> = self.frames.iter().map(|f| f.throttle).collect();
            for i in range.iter() {
                self.frames[i].throttle = clamp_throttle(value(&column, i));
            }
        }
        self.frames[range.iter()].iter_mut().for_each(|f| f.relabelled = true);
    }
}

fn clamp_steering(v: f64) -> f64 {
    v.clamp(-1.0, 1.0)
}

fn clamp_throttle(v: f64) -> f64 {
    v.clamp(0.0, 1.0)
}

/// `column` smoothed as a whole (ends renormalised): the training set's label smoothing.
pub fn smoothed(column: &[f64], smoothing: Smoothing) -> Vec<f64> {
    let kernel = kernel(smoothing, column.len());
    (0..column.len()).map(|i| convolve(column, i, &kernel)).collect()
}

/// Symmetric weights, centre at index `len / 2`, no wider than twice a column of `frames`
/// (weights beyond that never meet a frame).
fn kernel(smoothing: Smoothing, frames: usize) -> Vec<f64> {
    match smoothing {
        Smoothing::MovingAverage { window } => {
            // An even window is widened by one so that it stays centred.
            let half = (window.max(1) / 2).min(frames);
            vec![1.0; 2 * half + 1]
        }
        Smoothing::Gaussian { sigma } => {
            let sigma = if sigma.is_finite() && sigma > 0.0 { sigma } else { 1.0 };
            let half = ((3.0 * sigma).ceil().max(1.0) as usize).min(frames.max(1));
            (0..=2 * half)
                .map(|k| {
                    let x = k as f64 - half as f64;
                    (-0.5 * (x / sigma).powi(2)).exp()
                })
                .collect()
        }
    }
}

/// The kernel-weighted mean around `i`, renormalised where the kernel runs off either end.
fn convolve(column: &[f64], i: usize, kernel: &[f64]) -> f64 {
    let half = kernel.len() / 2;
    let (mut sum, mut weight) = (0.0, 0.0);
    for (k, w) in kernel.iter().enumerate() {
        let Some(j) = (i + k).checked_sub(half) else { continue };
        if let Some(v) = column.get(j) {
            sum += w * v;
            weight += w;
        }
    }
    if weight > 0.0 { sum / weight } else { column[i] }
}

impl Session {
    /// The effective view at the journal's current revision.
    pub fn effective(&self) -> EffectiveView {
        EffectiveView::of(self)
    }
}
