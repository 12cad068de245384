//! Every binding of every keymap maps to one [`Action`]: the vocabulary of the drive screen.
//!
//! Names are the `snake_case` strings used in the keymap files; [`Action::describe`] is the text
//! of the help overlay, which is generated from the keymap so it can never disagree with it.

use std::fmt;
use std::str::FromStr;

macro_rules! actions {
    ($($variant:ident = $name:literal, $help:literal;)*) => {
        /// What a key or a gamepad button does.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Action {
            $(#[doc = $help] $variant,)*
        }

        impl Action {
            /// Every action, in the order of the help overlay.
            pub const ALL: &'static [Action] = &[$(Action::$variant,)*];

            /// The keymap name.
            pub fn name(self) -> &'static str {
                match self { $(Action::$variant => $name,)* }
            }

            /// One line for the help overlay.
            pub fn describe(self) -> &'static str {
                match self { $(Action::$variant => $help,)* }
            }
        }
    };
}

actions! {
    Throttle = "throttle", "Accelerate while held (ramps up; releases ramp down).";
    Brake = "brake", "Brake while held.";
    SteerLeft = "steer_left", "Steer left while held (ramps toward full lock, returns to center).";
    SteerRight = "steer_right", "Steer right while held.";
    ToggleAutonomous = "toggle_autonomous", "Switch between manual and autonomous (needs a model).";
    HandBack = "hand_back", "End an intervention now: give control back to the model.";
    HoldSpeed = "hold_speed", "Hold the car's speed while you steer (a pedal, or again, lets go).";
    ToggleRecording = "toggle_recording", "Start or stop recording a session.";
    DiscardLast10s = "discard_last_10s", "Mark the last 10 seconds of the recording as deleted.";
    Bookmark = "bookmark", "Bookmark this moment in the recording.";
    Pause = "pause", "Pause or resume the simulator.";
    ResetCar = "reset_car", "Put the car back on the centerline, at rest.";
    SpeedCapUp = "speed_cap_up", "Raise the speed cap by 5 mph.";
    SpeedCapDown = "speed_cap_down", "Lower the speed cap by 5 mph.";
    SetSpeedUp = "set_speed_up", "Raise the model's set speed by 5 mph.";
    SetSpeedDown = "set_speed_down", "Lower the model's set speed by 5 mph.";
    Calibration = "calibration", "Show or hide the gamepad calibration view.";
    TrackMap = "track_map", "Show or hide the track map: the car, and where things went wrong.";
    Evaluate = "evaluate", "Evaluate the model: 5 laps from the next crossing (again: abort).";
    NextFailure = "next_failure", "Pick the next failure to practise (nearest ahead first; shown on the map).";
    Practice = "practice", "Practise a failure: the model drives from 5 s before it, again and again (again: stop).";
    OpenReview = "open_review", "Pick a session of the workspace and review it (the sim pauses).";
    ReviewFailure = "review_failure", "After a failed evaluation: review its recording at the failing frame.";
    OpenTrain = "open_train", "Open the train screen (the sim pauses; training goes on after leaving it).";
    History = "history", "Show or hide the workspace history: models, data, max stable speed, ALT.";
    LoadTrained = "load_trained", "Load the model the last training run wrote.";
    CursorUp = "cursor_up", "Train, picker: highlight the previous session.";
    CursorDown = "cursor_down", "Train, picker: highlight the next session.";
    OpenSession = "open_session", "Picker: open the highlighted session in review.";
    ToggleSession = "toggle_session", "Train: use the highlighted session or not.";
    CycleStage = "cycle_stage", "Train: steering, steering then throttle, or throttle on the loaded model.";
    MoreEpochs = "more_epochs", "Train: more epochs per stage.";
    FewerEpochs = "fewer_epochs", "Train: fewer epochs per stage.";
    StartTraining = "start_training", "Train: start training on the chosen sessions.";
    CancelTraining = "cancel_training", "Train: cancel the run (the best weights so far are kept).";
    EvaluateTrained = "evaluate_trained", "Train: evaluate the new model as the last one was, side by side.";
    Back = "back", "Train, picker, history: back to the drive screen.";
    StepBack = "step_back", "Review: previous frame.";
    StepForward = "step_forward", "Review: next frame.";
    Back1s = "back_1s", "Review: back one second.";
    Forward1s = "forward_1s", "Review: forward one second.";
    Back10s = "back_10s", "Review: back ten seconds.";
    Forward10s = "forward_10s", "Review: forward ten seconds.";
    FirstFrame = "first_frame", "Review: go to the first frame.";
    LastFrame = "last_frame", "Review: go to the last frame.";
    PlayPause = "play_pause", "Review: play or pause.";
    PlayFaster = "play_faster", "Review: play faster (1x, 2x, 4x).";
    PlaySlower = "play_slower", "Review: play slower.";
    PlayReverse = "play_reverse", "Review: play backwards or forwards.";
    NextEvent = "next_event", "Review: jump to the next event of the chosen kind.";
    PrevEvent = "prev_event", "Review: jump to the previous event of the chosen kind.";
    EventKind = "event_kind", "Review: choose the kind of event the jumps go to.";
    GoTo = "goto", "Review: go to a frame (1200) or a time (95.5s).";
    MarkIn = "mark_in", "Review: start the selection here.";
    MarkOut = "mark_out", "Review: end the selection here.";
    ClearSelection = "clear_selection", "Review: clear the selection (or close a prompt).";
    DeleteSelection = "delete_selection", "Review: delete the selected frames (undoable).";
    RestoreSelection = "restore_selection", "Review: bring deleted frames in the selection back.";
    TagSelection = "tag_selection", "Review: tag the selection.";
    CycleLabels = "cycle_labels", "Review: which labels relabels change (steering, throttle, both).";
    SetLabels = "set_labels", "Review: set the selection's labels to a value.";
    ScaleLabels = "scale_labels", "Review: multiply the selection's labels.";
    OffsetLabels = "offset_labels", "Review: add to the selection's labels.";
    SmoothLabels = "smooth_labels", "Review: smooth the selection (5 = moving average, g2 = Gaussian).";
    InterpolateLabels = "interpolate_labels", "Review: straight line between the selection's ends.";
    ShiftLabels = "shift_labels", "Review: shift the selection's labels in time by N frames.";
    Overdub = "overdub", "Review: play the selection and record new labels live.";
    Undo = "undo", "Review: undo the last edit.";
    Redo = "redo", "Review: redo.";
    LargestDisagreement = "largest_disagreement", "Review: jump to where the model disagrees most.";
    Diagnostics = "diagnostics", "Review: show or hide the dataset diagnostics.";
    LogOlder = "log_older", "Scroll the event log back.";
    LogNewer = "log_newer", "Scroll the event log forward, to the latest line.";
    Dismiss = "dismiss", "Dismiss the evaluation verdict pinned above the event log (and the help or map).";
    Help = "help", "Show or hide this help.";
    Quit = "quit", "Quit (stops recording cleanly).";
}

impl Action {
    /// Whether the action lasts while its key is held (driving) rather than firing once.
    pub fn is_held(self) -> bool {
        matches!(self, Self::Throttle | Self::Brake | Self::SteerLeft | Self::SteerRight)
    }
}

impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An action name that does not exist.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown action `{0}`")]
pub struct UnknownAction(pub String);

impl FromStr for Action {
    type Err = UnknownAction;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL.iter().copied().find(|a| a.name() == s).ok_or_else(|| UnknownAction(s.into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_are_unique() {
        let mut seen = std::collections::HashSet::new();
        for &a in Action::ALL {
            assert_eq!(a.name().parse::<Action>(), Ok(a));
            assert!(seen.insert(a.name()), "duplicate name {a}");
            assert!(!a.describe().is_empty());
        }
        assert_eq!("fly".parse::<Action>(), Err(UnknownAction("fly".into())));
    }
}
