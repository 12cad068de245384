//! Events on the review timeline: laps, interventions, edge excursions, collisions, bookmarks,
//! deleted and edited ranges, each as "starts at frame i", and the jumps between them.

use crate::recording::ControlMode;
use crate::recording::reader::Session;
use crate::recording::view::EffectiveView;

/// A kind of timeline event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    /// Any of the kinds below.
    Any,
    /// A lap was completed.
    Lap,
    /// The expert took over from the model.
    Intervention,
    /// A wheel went beyond an edge line.
    Edge,
    /// A collision.
    Collision,
    /// A bookmark.
    Bookmark,
    /// A deleted range starts.
    Deleted,
    /// A relabelled range starts.
    Edited,
}

impl EventKind {
    /// All, in the order `event_kind` cycles through them.
    pub const ALL: [Self; 8] = [
        Self::Any,
        Self::Lap,
        Self::Intervention,
        Self::Edge,
        Self::Collision,
        Self::Bookmark,
        Self::Deleted,
        Self::Edited,
    ];

    /// Name for the status line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Any => "any event",
            Self::Lap => "lap",
            Self::Intervention => "intervention",
            Self::Edge => "edge excursion",
            Self::Collision => "collision",
            Self::Bookmark => "bookmark",
            Self::Deleted => "deleted range",
            Self::Edited => "edited range",
        }
    }

    /// The next kind in the cycle.
    pub fn next(self) -> Self {
        let i = Self::ALL.iter().position(|k| *k == self).unwrap_or(0);
        Self::ALL[(i + 1) % Self::ALL.len()]
    }
}

/// Per-frame facts the marks are made of; slot 0 is unused (laps are transitions).
fn facts(session: &Session, view: &EffectiveView, i: usize) -> [bool; 7] {
    let r = session.frames[i].record.as_ref();
    let v = &view.frames[i];
    [
        false,
        r.is_some_and(|r| r.control == ControlMode::Intervention),
        r.and_then(|r| r.off_edge).unwrap_or(false),
        r.and_then(|r| r.collision).unwrap_or(false),
        v.tags.iter().any(|t| t == "bookmark"),
        v.deleted,
        v.relabelled,
    ]
}

/// Whether an event of `kind` starts at frame `i`.
pub fn starts(session: &Session, view: &EffectiveView, kind: EventKind, i: usize) -> bool {
    if i >= session.frames.len() || i >= view.frames.len() {
        return false;
    }
    let lap_of = |j: usize| session.frames[j].record.as_ref().and_then(|r| r.lap);
    let lap_change = i > 0 && lap_of(i) > lap_of(i - 1);
    let now = facts(session, view, i);
    let before = if i > 0 { facts(session, view, i - 1) } else { [false; 7] };
    let rising = |k: usize| now[k] && !before[k];
    match kind {
        EventKind::Lap => lap_change,
        EventKind::Intervention => rising(1),
        EventKind::Edge => rising(2),
        // Each collision frame is its own event (the sim reports one per contact).
        EventKind::Collision => now[3],
        EventKind::Bookmark => rising(4),
        EventKind::Deleted => rising(5),
        EventKind::Edited => rising(6),
        EventKind::Any => lap_change || (1..7).any(rising) || now[3],
    }
}

/// The next frame after `from` where an event of `kind` starts.
pub fn next(
    session: &Session,
    view: &EffectiveView,
    kind: EventKind,
    from: usize,
) -> Option<usize> {
    (from + 1..session.frames.len()).find(|&i| starts(session, view, kind, i))
}

/// The last frame before `from` where an event of `kind` starts.
pub fn previous(
    session: &Session,
    view: &EffectiveView,
    kind: EventKind,
    from: usize,
) -> Option<usize> {
    (0..from.min(session.frames.len())).rev().find(|&i| starts(session, view, kind, i))
}

/// The mark of one frame, by priority: collision, edge, intervention, bookmark, lap, deleted,
/// relabelled, nothing. Computed once per journal revision (a 50,000-frame overview is drawn
/// from this, not re-derived each frame).
pub fn frame_mark(app_session: &Session, view: &EffectiveView, i: usize) -> char {
    let f = &view.frames[i];
    if starts(app_session, view, EventKind::Collision, i) {
        'C'
    } else if starts(app_session, view, EventKind::Edge, i) {
        'E'
    } else if starts(app_session, view, EventKind::Intervention, i) {
        'I'
    } else if f.tags.iter().any(|t| t == "bookmark") {
        'B'
    } else if starts(app_session, view, EventKind::Lap, i) {
        '|'
    } else if f.deleted {
        'x'
    } else if f.relabelled {
        '~'
    } else {
        '·'
    }
}

/// Every frame's mark at the view's revision.
pub fn marks_of(session: &Session, view: &EffectiveView) -> Vec<char> {
    (0..session.frames.len().min(view.frames.len())).map(|i| frame_mark(session, view, i)).collect()
}
