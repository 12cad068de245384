//! The drive screen's event log: lines stamped on one clock (the app decides which), scrolled
//! back and forth by the reader, and the last evaluation's verdict pinned above them until
//! dismissed. Plain data: the app pushes, the screen reads.

use std::collections::VecDeque;
use std::sync::Arc;

/// Lines kept; older ones are dropped.
const LINES: usize = 500;
/// Lines one press of the log's scroll keys moves.
pub const SCROLL_STEP: usize = 5;

/// The evaluation verdict pinned above the event log until dismissed.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// Whether the model passed.
    pub pass: bool,
    /// The verdict line.
    pub text: String,
}

/// Recent messages with their times, newest last.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EventLog {
    /// Shared text: each screen's snapshot of the state copies the log, and the lines do not
    /// change once written (500 strings copied per screen made the loop's hand-over of a
    /// screen three times as long once the log had filled).
    lines: VecDeque<(f64, Arc<str>)>,
    /// Lines the view is scrolled back by (0: the latest are shown).
    pub scroll: usize,
    /// The last evaluation's verdict, until dismissed.
    pub verdict: Option<Verdict>,
}

impl EventLog {
    /// Adds a line at time `at`. A view scrolled back stays on the lines it shows.
    pub fn push(&mut self, at: f64, message: String) {
        if self.lines.len() == LINES {
            self.lines.pop_front();
        }
        self.lines.push_back((at, message.into()));
        if self.scroll > 0 {
            self.scroll = (self.scroll + 1).min(self.lines.len() - 1);
        }
    }

    /// Scrolls back (`older`) or forward by [`SCROLL_STEP`] lines.
    pub fn scroll_by(&mut self, older: bool) {
        self.scroll = if older {
            (self.scroll + SCROLL_STEP).min(self.lines.len().saturating_sub(1))
        } else {
            self.scroll.saturating_sub(SCROLL_STEP)
        };
    }

    /// Every line kept, oldest first.
    pub fn iter(&self) -> std::collections::vec_deque::Iter<'_, (f64, Arc<str>)> {
        self.lines.iter()
    }

    /// The newest line.
    pub fn back(&self) -> Option<&(f64, Arc<str>)> {
        self.lines.back()
    }

    /// Lines kept.
    pub fn len(&self) -> usize {
        self.lines.len()
    }

    /// True before the first line.
    pub fn is_empty(&self) -> bool {
        self.lines.is_empty()
    }
}

impl<'a> IntoIterator for &'a EventLog {
    type Item = &'a (f64, Arc<str>);
    type IntoIter = std::collections::vec_deque::Iter<'a, (f64, Arc<str>)>;

    fn into_iter(self) -> Self::IntoIter {
        self.lines.iter()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scrolled_view_stays_put_and_the_oldest_lines_go() {
        let mut log = EventLog::default();
        for i in 0..LINES + 3 {
            log.push(i as f64, format!("line {i}"));
        }
        assert_eq!(log.len(), LINES);
        assert_eq!(&*log.iter().next().unwrap().1, "line 3");
        log.scroll_by(true);
        assert_eq!(log.scroll, SCROLL_STEP);
        log.push(0.0, "new".into());
        assert_eq!(log.scroll, SCROLL_STEP + 1, "the view keeps its lines");
        log.scroll_by(false);
        log.scroll_by(false);
        assert_eq!(log.scroll, 0);
    }
}
