//! The train screen's part of [`App::update`]: opening and leaving it, its keys, the worker's
//! reports, and loading the result into the drive screen.

use crossterm::event::{KeyEvent, KeyEventKind};

use super::state::{Comparison, Phase, TrainRequest, TrainRun, TrainUpdate};
use crate::eval::EvalReport;
use crate::input::Action;
use crate::input::keys::KeyChord;
use crate::link::LinkCommand;
use crate::train::Stage;
use crate::tui::app::{App, Recording};
use crate::tui::command::Command;
use crate::tui::screen::Screen;
use crate::workspace::SessionSummary;

const EPOCH_STEPS: [u32; 12] = [1, 2, 3, 5, 10, 20, 30, 50, 100, 200, 500, 1000];

impl App {
    /// Opens the train screen: the sim pauses, the loop lists the sessions and finds the loaded
    /// model's last evaluation.
    pub(crate) fn open_train(&mut self, out: &mut Vec<Command>) {
        if !matches!(self.recording, Recording::Off) {
            self.say("stop recording first (r), then train");
            return;
        }
        if self.evaluation.is_some() {
            self.say("an evaluation is running: let it finish or abort it (e) first");
            return;
        }
        self.screen = Screen::Train;
        self.train.reading = true;
        out.push(Command::Link(LinkCommand::Pause(true)));
        out.push(Command::OpenTrain { model: self.model.as_ref().map(|m| m.path.to_string()) });
    }

    /// The loop's answer to [`Command::OpenTrain`].
    pub(crate) fn train_setup(
        &mut self,
        sessions: Vec<SessionSummary>,
        previous_eval: Option<Box<EvalReport>>,
    ) {
        if sessions.is_empty() {
            self.say("no sessions in the workspace yet: record one with r");
        }
        self.train.set_sessions(sessions);
        self.train.previous_eval = previous_eval.map(|e| *e);
    }

    fn close_train(&mut self, out: &mut Vec<Command>) {
        self.screen = Screen::Drive;
        out.push(Command::Link(LinkCommand::Pause(self.paused)));
    }

    /// Keys while the train screen is shown.
    pub(crate) fn train_key(&mut self, t: f64, key: &KeyEvent, out: &mut Vec<Command>) {
        if key.kind == KeyEventKind::Release {
            return;
        }
        let Some(action) =
            KeyChord::from_event(key).and_then(|c| self.keymap.train_keys.get(&c).copied())
        else {
            return;
        };
        let screen = &mut self.train;
        match action {
            Action::CursorUp => screen.cursor = screen.cursor.saturating_sub(1),
            Action::CursorDown => {
                screen.cursor = (screen.cursor + 1).min(screen.sessions.len().saturating_sub(1));
            }
            Action::ToggleSession => {
                if let Some(c) = screen.chosen.get_mut(screen.cursor) {
                    *c = !*c;
                }
            }
            Action::CycleStage => {
                screen.stage = match screen.stage {
                    Stage::Steering => Stage::Both,
                    Stage::Both => Stage::Throttle,
                    Stage::Throttle => Stage::Steering,
                };
            }
            Action::MoreEpochs | Action::FewerEpochs => {
                let now = screen.epochs;
                screen.epochs = if action == Action::MoreEpochs {
                    EPOCH_STEPS.iter().copied().find(|&e| e > now).unwrap_or(now)
                } else {
                    EPOCH_STEPS.iter().rev().copied().find(|&e| e < now).unwrap_or(now)
                };
            }
            Action::StartTraining => self.start_training(t, out),
            Action::CancelTraining => self.cancel_training(out),
            Action::LoadTrained => self.load_trained(out),
            Action::EvaluateTrained => self.compare(out),
            Action::Back => self.close_train(out),
            Action::Help => self.show_help = !self.show_help,
            Action::Quit => self.action(t, Action::Quit, out),
            _ => {}
        }
    }

    fn start_training(&mut self, t: f64, out: &mut Vec<Command>) {
        if self.train.run.as_ref().is_some_and(TrainRun::running) {
            self.say("a training run is in progress: cancel it (c) first");
            return;
        }
        let sessions = self.train.chosen_paths();
        if sessions.is_empty() {
            self.say("choose at least one session (space)");
            return;
        }
        let stage = self.train.stage;
        let init = match (stage, &self.model) {
            (Stage::Throttle, Some(m)) if m.heads.steering => Some(m.path.to_string()),
            (Stage::Throttle, _) => {
                self.say("throttle trains on the loaded model's frozen backbone: load one first");
                return;
            }
            _ => None,
        };
        let request =
            TrainRequest { sessions, stage, epochs: self.train.epochs, init: init.map(Into::into) };
        self.say(format!(
            "training {} for {} epochs on {} session(s)",
            stage,
            request.epochs,
            request.sessions.len()
        ));
        self.train.run = Some(TrainRun::new(request.clone(), t));
        self.train.comparison = None;
        out.push(Command::StartTraining(Box::new(request)));
    }

    fn cancel_training(&mut self, out: &mut Vec<Command>) {
        match self.train.run.as_mut() {
            Some(run) if run.running() => {
                run.phase = Phase::Cancelling;
                out.push(Command::CancelTraining);
                self.say("cancelling: the best weights so far will be kept");
            }
            _ => self.say("no training run to cancel"),
        }
    }

    /// Loads the last run's model into the drive screen.
    pub(crate) fn load_trained(&mut self, out: &mut Vec<Command>) {
        match self.train.run.as_ref().map(|r| &r.phase) {
            Some(Phase::Finished { path, .. }) => {
                out.push(Command::Link(LinkCommand::LoadModel(path.clone())));
            }
            Some(Phase::Loading | Phase::Training | Phase::Cancelling) => {
                self.say("training is still running");
            }
            _ => self.say("no trained model yet: train one on the train screen (t)"),
        }
    }

    fn compare(&mut self, out: &mut Vec<Command>) {
        if self.train.comparison == Some(Comparison::Running) {
            self.say("the new model is being evaluated");
            return;
        }
        match self.train.run.as_ref().map(|r| r.phase.clone()) {
            Some(Phase::Finished { path, .. }) => {
                self.train.comparison = Some(Comparison::Running);
                let how = self.train.previous_eval.as_ref().map_or_else(
                    || format!("{} laps", crate::tui::live_eval::LAPS),
                    |p| format!("as the last one: {} laps on {}", p.laps_requested, p.track),
                );
                self.say(format!("evaluating the new model {how}"));
                out.push(Command::Compare(path));
            }
            _ => self.say("no trained model to evaluate yet"),
        }
    }

    /// The comparison's result: beside the previous evaluation, and into the history.
    fn compared(&mut self, result: Result<Box<EvalReport>, String>, out: &mut Vec<Command>) {
        match result {
            Ok(report) => {
                let alt = report.alt_s.map_or_else(|| "-".into(), |a| format!("{a:.2} s"));
                self.say(format!(
                    "new model: {} ({}), ALT {alt}",
                    if report.verdict.pass { "PASS" } else { "FAIL" },
                    report.verdict.reason
                ));
                out.push(Command::RecordEval(report.clone()));
                self.train.comparison = Some(Comparison::Done(report));
            }
            Err(message) => {
                self.say(format!("the new model's evaluation failed: {message}"));
                self.train.comparison = Some(Comparison::Failed(message));
            }
        }
    }

    /// A report from the training worker.
    pub(crate) fn train_update(&mut self, t: f64, update: TrainUpdate, out: &mut Vec<Command>) {
        if let TrainUpdate::Compared(result) = update {
            self.compared(result, out);
            return;
        }
        let Some(run) = self.train.run.as_mut() else { return };
        match update {
            TrainUpdate::Loaded { train, val, skipped, seconds } => {
                run.samples = Some((train, val));
                run.training_t = Some(t);
                if run.phase == Phase::Loading {
                    run.phase = Phase::Training;
                }
                let skipped = if skipped > 0 {
                    format!(", {skipped} unreadable images skipped")
                } else {
                    String::new()
                };
                self.say(format!(
                    "training on {train} samples, validating on {val} (decoded in {seconds:.1} s{skipped})"
                ));
            }
            TrainUpdate::Progress(event) => {
                run.progress(&event);
                if let crate::train::TrainEvent::Epoch(e) = event
                    && e.best
                {
                    let loss = e.val_loss.unwrap_or(e.train_loss);
                    self.say(format!(
                        "{} epoch {}: best so far, {loss:.5}",
                        e.head.name(),
                        e.epoch
                    ));
                }
            }
            TrainUpdate::Finished { path, report } => {
                run.phase = Phase::Finished { path: path.clone(), cancelled: report.cancelled };
                let key = self.keymap.bindings_of(Action::LoadTrained).0.first().cloned();
                let how = key.map_or_else(String::new, |k| format!(": {k} loads it"));
                self.say(format!("trained model saved to {}{how}", path.display()));
            }
            TrainUpdate::Failed(message) => {
                run.phase = Phase::Failed(message.clone());
                self.say(format!("training failed: {message}"));
            }
            TrainUpdate::Compared(_) => {}
        }
    }
}
