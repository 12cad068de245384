//! The session picker: the workspace's sessions, newest first, over the drive screen; the
//! highlighted one opens in review. Its keys are the keymap's `[picker]` section.

use crate::input::Action;
use crate::workspace::SessionSummary;

/// The picker's state.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Picker {
    /// The sessions, newest first (never empty).
    pub sessions: Vec<SessionSummary>,
    /// The highlighted one.
    pub selected: usize,
}

/// What a key did to the picker.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PickerOutcome {
    /// It stays open.
    Open,
    /// It closed without a choice.
    Closed,
    /// This session was chosen.
    Chosen(std::path::PathBuf),
    /// The user quit.
    Quit,
}

impl Picker {
    /// A picker over `sessions`, the first highlighted; `None` when there are none.
    pub fn new(sessions: Vec<SessionSummary>) -> Option<Self> {
        (!sessions.is_empty()).then_some(Self { sessions, selected: 0 })
    }

    /// Applies one of the `[picker]` section's actions.
    pub fn act(&mut self, action: Action) -> PickerOutcome {
        match action {
            Action::CursorUp => self.selected = self.selected.saturating_sub(1),
            Action::CursorDown => {
                self.selected = (self.selected + 1).min(self.sessions.len().saturating_sub(1));
            }
            Action::OpenSession => {
                return self
                    .sessions
                    .get(self.selected)
                    .map_or(PickerOutcome::Closed, |s| PickerOutcome::Chosen(s.path.clone()));
            }
            Action::Back => return PickerOutcome::Closed,
            Action::Quit => return PickerOutcome::Quit,
            _ => {}
        }
        PickerOutcome::Open
    }
}
