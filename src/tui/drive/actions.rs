//! The drive screen's one-shot actions: engage and hand back, record, discard, bookmark, the
//! speed cap and set speed, pause and reset, and opening the other screens.

use crate::input::Action;
use crate::link::LinkCommand;
use crate::recording::edits::{Edit, FrameRange};
use crate::tui::app::{App, DISCARD_S, Recording};
use crate::tui::command::Command;
use crate::tui::control::Mode;
use crate::tui::event_log::SCROLL_STEP;

const SPEED_STEP_MPH: f64 = 5.0;
const MAX_SPEED_MPH: f64 = 150.0;

impl App {
    /// `toggle_recording`: starts a session with all three cameras, or closes the one open
    /// (tagging the practice try in progress first).
    fn toggle_recording(&mut self, out: &mut Vec<Command>) {
        match self.recording {
            Recording::Off => {
                self.recording = Recording::Starting;
                out.push(Command::Link(LinkCommand::AllCameras(true)));
                out.push(Command::StartRecording(self.recording_setup(true)));
            }
            Recording::Starting => {}
            Recording::On { .. } => {
                self.tag_practice_try(out);
                if let Some(run) = &mut self.practice {
                    run.started_recording = false;
                    run.try_from = None;
                }
                self.recording = Recording::Off;
                out.push(Command::StopRecording);
                out.push(Command::Link(LinkCommand::AllCameras(false)));
            }
        }
    }

    /// Whether the link can pause and reset its simulator (the Unity sim cannot).
    fn controls_sim(&self) -> bool {
        self.link.as_ref().is_none_or(|l| l.controls_sim)
    }

    pub(crate) fn action(&mut self, t: f64, action: Action, out: &mut Vec<Command>) {
        match action {
            Action::ToggleAutonomous => match self.control.mode {
                Mode::Manual if self.model.is_none() => {
                    self.say("no model loaded: staying manual (pitwall drive --model FILE)");
                }
                Mode::Manual => {
                    let commands = self.control.engage(t);
                    self.send_control(commands, out);
                    self.say("autonomous: the model drives; any input takes over");
                }
                Mode::Autonomous | Mode::Intervening => {
                    let commands = self.control.disengage(Some(self.speed_mph()));
                    self.send_control(commands, out);
                    self.say("manual");
                }
            },
            Action::HandBack => {
                let commands = self.control.hand_back(t);
                if !commands.is_empty() {
                    self.say("handed back to the model");
                }
                self.send_control(commands, out);
            }
            Action::ToggleRecording => self.toggle_recording(out),
            Action::DiscardLast10s => self.discard(out),
            Action::Bookmark => match &self.recording {
                Recording::On { submitted, .. } if *submitted > 0 => {
                    let at = *submitted as usize - 1;
                    out.push(Command::Edit(Edit::Tag {
                        range: FrameRange::new(at, at + 1),
                        tag: "bookmark".into(),
                    }));
                    self.say(format!("bookmarked frame {at}"));
                }
                _ => self.say("bookmarks mark recorded frames: start recording first"),
            },
            Action::Evaluate | Action::ResetCar if self.practice.is_some() => {
                self.say("practising: P stops it first");
            }
            Action::Practice => self.toggle_practice(t, out),
            Action::NextFailure => self.next_failure(),
            Action::HoldSpeed
            | Action::Pause
            | Action::ResetCar
            | Action::LogOlder
            | Action::LogNewer
            | Action::Dismiss => self.aid_action(action, out),
            Action::SpeedCapUp | Action::SpeedCapDown => {
                let step =
                    if action == Action::SpeedCapUp { SPEED_STEP_MPH } else { -SPEED_STEP_MPH };
                self.speed_cap_mph =
                    (self.speed_cap_mph + step).clamp(SPEED_STEP_MPH, MAX_SPEED_MPH);
                out.push(Command::Link(LinkCommand::SpeedCap(self.speed_cap_mph)));
            }
            Action::SetSpeedUp | Action::SetSpeedDown => {
                let step =
                    if action == Action::SetSpeedUp { SPEED_STEP_MPH } else { -SPEED_STEP_MPH };
                self.set_speed_mph =
                    (self.set_speed_mph + step).clamp(SPEED_STEP_MPH, MAX_SPEED_MPH);
                out.push(Command::Link(LinkCommand::SetSpeed(self.set_speed_mph)));
            }
            Action::Calibration => self.show_calibration = !self.show_calibration,
            Action::TrackMap if self.link.as_ref().is_some_and(|l| l.map.is_some()) => {
                self.show_map = !self.show_map;
            }
            Action::TrackMap => {
                self.say("this simulator draws no track map (the Unity sim keeps its track)");
            }
            Action::Evaluate => self.toggle_evaluation(t, out),
            Action::OpenReview => {
                if matches!(self.recording, Recording::Off) {
                    out.push(Command::ListSessions);
                } else {
                    self.say("stop recording first (r), then review");
                }
            }
            Action::OpenTrain => self.open_train(out),
            Action::History => self.toggle_history(out),
            Action::ReviewFailure => self.review_failure(out),
            Action::LoadTrained => self.load_trained(out),
            Action::Help => self.show_help = !self.show_help,
            Action::Quit => {
                self.quitting = true;
                self.tag_practice_try(out);
                if matches!(self.recording, Recording::On { .. }) {
                    out.push(Command::StopRecording);
                }
            }
            // Driving keys act through the keyboard ramps; review's actions mean nothing here.
            _ => {}
        }
    }

    /// The speed hold, pause and reset, and the event log's keys.
    fn aid_action(&mut self, action: Action, out: &mut Vec<Command>) {
        match action {
            Action::HoldSpeed => match self.control.toggle_hold(self.speed_mph(), self.now) {
                Some(command) => self.send_control([command], out),
                None => self.say("hold speed: get moving first"),
            },
            Action::Pause if !self.controls_sim() => {
                self.say("the Unity sim cannot be paused from pitwall: pause it in the sim");
            }
            Action::Pause => {
                self.paused = !self.paused;
                self.say(if self.paused { "paused" } else { "resumed" });
                out.push(Command::Link(LinkCommand::Pause(self.paused)));
            }
            Action::ResetCar if !self.controls_sim() => {
                self.say("the Unity sim cannot reset the car from pitwall: reset it in the sim");
            }
            Action::ResetCar => {
                self.say("car reset to the centerline, at rest");
                out.push(Command::Link(LinkCommand::ResetCar));
            }
            // While the help is shown the log's keys scroll it instead.
            Action::LogOlder if self.show_help => {
                self.help_scroll = self.help_scroll.saturating_sub(SCROLL_STEP);
            }
            Action::LogNewer if self.show_help => {
                self.help_scroll = (self.help_scroll + SCROLL_STEP).min(Action::ALL.len());
            }
            Action::LogOlder | Action::LogNewer => self.log.scroll_by(action == Action::LogOlder),
            Action::Dismiss => {
                self.log.verdict = None;
                self.show_help = false;
                self.show_map = false;
            }
            _ => {}
        }
    }

    /// Deletes the frames of the last [`DISCARD_S`] seconds (an edit: the files stay).
    fn discard(&mut self, out: &mut Vec<Command>) {
        let Recording::On { submitted, .. } = self.recording else {
            self.say("nothing to discard: not recording");
            return;
        };
        let Some(&last) = self.recorded_times.back() else { return };
        let kept = self.recorded_times.iter().filter(|&&t| t <= last - DISCARD_S).count();
        let dropped = self.recorded_times.len() - kept;
        let end = submitted as usize;
        let start = end - dropped;
        out.push(Command::Edit(Edit::Delete { range: FrameRange::new(start, end) }));
        self.recorded_times.clear();
        self.say(format!(
            "discarded frames {start}..{end} (last {DISCARD_S:.0} s; undo in review)"
        ));
    }
}
