//! The drive screen's "evaluate" action: the same protocol as `pitwall eval`, live. The model
//! takes the car; timing starts at the next start/finish crossing; after N laps, or at the first
//! collision, the verdict goes to the event log and the workspace history. The expert may drive
//! along and take over; interventions are counted per lap. Pressing the key again aborts.
//!
//! The run is recorded (center camera) unless a recording is already on, so that a failed
//! evaluation can be reviewed at the frame where it failed (`F`), and `r` goes straight back to
//! driving with recording on. What such a recording's `session.toml` says, for this run and for
//! `r`, comes from [`App::recording_setup`]: the model and speeds in force, and the cameras
//! actually written.

use crate::eval::{EvalReport, LapSummary, judge};
use crate::link::LinkFrame;
use crate::sim::race::Incident;
use crate::tui::app::{App, ModelState, Recording};
use crate::tui::command::Command;
use crate::tui::control::Mode;
use crate::tui::event_log::Verdict;
use crate::tui::live_eval::{EvalProgress, LAPS, LiveEval};
use crate::tui::recording_setup::RecordingSetup;

impl App {
    /// Where the evaluation in progress is, if one runs.
    pub fn evaluation_progress(&self) -> Option<EvalProgress> {
        let e = self.evaluation.as_ref()?;
        Some(match e.first_lap {
            None => {
                let truth = self.last_frame.as_ref().and_then(|f| f.frame.truth);
                let length = self.link.as_ref().and_then(|l| l.lap_length_m);
                let metres = truth.zip(length).map(|(t, l)| (1.0 - t.lap_progress) * l);
                EvalProgress::WaitingForTheLine { metres }
            }
            Some(first) => {
                let done = self.laps.completed.len().saturating_sub(first);
                EvalProgress::Lap((done as u32 + 1).min(LAPS))
            }
        })
    }

    /// Starts or aborts an evaluation.
    pub(crate) fn toggle_evaluation(&mut self, t: f64, out: &mut Vec<Command>) {
        if let Some(e) = self.evaluation.take() {
            self.say("evaluation aborted");
            self.return_the_car(&e, out);
            self.stop_evaluation_recording(&e, out);
            return;
        }
        if self.model.is_none() {
            self.say("no model loaded: nothing to evaluate (pitwall drive --model FILE)");
            return;
        }
        let driver_before = self.control.mode;
        if self.control.mode == Mode::Manual {
            let commands = self.control.engage(t);
            self.send_control(commands, out);
        }
        let recorded = matches!(self.recording, Recording::Off);
        if recorded {
            self.recording = Recording::Starting;
            out.push(Command::StartRecording(self.recording_setup(false)));
        }
        self.failed_eval = None;
        self.log.verdict = None;
        self.evaluation = Some(LiveEval {
            recorded,
            failure_frame: None,
            first_lap: None,
            collision_lap: None,
            interventions_at_start: self.control.interventions,
            offset_sum: 0.0,
            frames: 0,
            started_t: t,
            driver_before,
            incidents: Vec::new(),
        });
        self.say(format!(
            "evaluating: {LAPS} laps from the next start/finish crossing; press again to abort"
        ));
    }

    /// Follows the evaluation through one frame.
    pub(crate) fn evaluation_frame(&mut self, t: f64, frame: &LinkFrame, out: &mut Vec<Command>) {
        let completed = self.laps.completed.len();
        let Some(e) = self.evaluation.as_mut() else { return };
        let Some(truth) = frame.frame.truth else {
            self.evaluation = None;
            self.say("this simulator reports no laps: the evaluation needs the built-in one");
            return;
        };
        let Some(first) = e.first_lap else {
            if !frame.laps.is_empty() {
                e.first_lap = Some(completed);
                e.interventions_at_start = self.control.interventions;
            } else if truth.collision {
                // A model that cannot reach the line fails in its first lap, as it does
                // headless; waiting for a crossing would never end.
                e.collision_lap = Some(1);
                e.incidents.extend(frame.incidents.iter().map(|i| Incident { lap: 1, ..*i }));
                if let Recording::On { submitted, .. } = self.recording {
                    e.failure_frame = submitted.checked_sub(1);
                }
                self.finish_evaluation(t, completed, out);
            }
            return;
        };
        e.offset_sum += truth.lateral_offset_m.abs();
        e.frames += 1;
        let lap = (completed - first) as u32 + 1;
        e.incidents.extend(frame.incidents.iter().map(|i| Incident { lap, ..*i }));
        if truth.collision {
            e.collision_lap = Some((completed - first) as u32 + 1);
            // The frame was recorded just before this: the recording's last.
            if let Recording::On { submitted, .. } = self.recording {
                e.failure_frame = submitted.checked_sub(1);
            }
        }
        if e.collision_lap.is_some() || completed - first >= LAPS as usize {
            self.finish_evaluation(t, first, out);
        }
    }

    fn finish_evaluation(&mut self, t: f64, first: usize, out: &mut Vec<Command>) {
        let Some(mut e) = self.evaluation.take() else { return };
        let laps: Vec<_> =
            self.laps.completed[first..].iter().copied().take(LAPS as usize).collect();
        let verdict = judge(LAPS, &laps, e.collision_lap);
        let failed_at = match (&self.recording, verdict.pass) {
            (Recording::On { dir, submitted, .. }, false) => {
                Some((dir.clone(), e.failure_frame.unwrap_or(submitted.saturating_sub(1)) as usize))
            }
            _ => None,
        };
        let summary = LapSummary::of(&laps);
        let interventions = self.control.interventions - e.interventions_at_start;
        let text = format!(
            "evaluation {}: {}; ALT {}; {} edge excursions; {interventions} interventions",
            if verdict.pass { "PASS" } else { "FAIL" },
            verdict.reason,
            summary.alt_s.map_or_else(|| "-".into(), |a| format!("{a:.2} s")),
            summary.edge_excursions
        );
        self.say(text.clone());
        self.log.verdict = Some(Verdict { pass: verdict.pass, text });
        let steering_only = self.model.as_ref().is_some_and(ModelState::steers_only);
        let report = EvalReport {
            model: self.model.as_ref().map(|m| m.path.to_string()).unwrap_or_default(),
            // The track's own name, as `pitwall eval` records it, so the history groups the two.
            track: self
                .link
                .as_ref()
                .map(|l| l.map.as_ref().map_or_else(|| l.name.clone(), |m| m.name.clone()))
                .unwrap_or_default(),
            world: self.link.as_ref().and_then(|l| l.world.clone()),
            laps_requested: LAPS,
            set_speed_mph: steering_only.then_some(self.set_speed_mph),
            speed_cap_mph: self.speed_cap_mph,
            alt_s: summary.alt_s,
            edge_excursions: summary.edge_excursions,
            edge_excursions_per_lap: summary.edge_excursions_per_lap,
            edge_time_s: summary.edge_time_s,
            mean_abs_offset_m: if e.frames > 0 { e.offset_sum / e.frames as f64 } else { 0.0 },
            max_speed_mph: summary.max_speed_mph,
            sim_s: laps.iter().map(|l| l.time_s).sum(),
            wall_s: t - e.started_t,
            interventions: Some(interventions),
            laps,
            incidents: std::mem::take(&mut e.incidents),
            verdict,
        };
        out.push(Command::RecordEval(Box::new(report)));
        self.return_the_car(&e, out);
        self.stop_evaluation_recording(&e, out);
        if let Some((dir, frame)) = failed_at {
            self.say(format!(
                "F: review the failure (frame {frame} of {}) · r: drive again, recording",
                dir.display()
            ));
            self.failed_eval = Some((dir, frame));
        }
    }

    /// The car's speed in the latest frame, mph.
    pub fn speed_mph(&self) -> f64 {
        self.last_frame.as_ref().map_or(0.0, |f| f.frame.speed_mph)
    }

    /// The speed a takeover keeps: the cruise control's set speed when the model steers only
    /// (the speed it was holding), else the speed the car has.
    pub(crate) fn takeover_speed_mph(&self) -> f64 {
        match &self.model {
            Some(m) if m.steers_only() => self.set_speed_mph,
            _ => self.speed_mph(),
        }
    }

    /// Gives the car back to whoever drove before the evaluation: the expert at the speed the
    /// car has (held until a pedal is touched), or the model, which goes on driving.
    fn return_the_car(&mut self, e: &LiveEval, out: &mut Vec<Command>) {
        if e.driver_before == Mode::Manual && self.control.mode != Mode::Manual {
            let commands = self.control.disengage(Some(self.speed_mph()));
            self.send_control(commands, out);
        }
    }

    /// What the next recording's `session.toml` should say (`all_cameras`: whether the left
    /// and right cameras are to be written too, where the simulator has them).
    pub(crate) fn recording_setup(&self, all_cameras: bool) -> RecordingSetup {
        let side = all_cameras && self.link.as_ref().is_some_and(|l| l.side_cameras);
        let cameras: &[&str] = if side { &["center", "left", "right"] } else { &["center"] };
        RecordingSetup {
            model: self.model.as_ref().map(|m| m.path.to_string()),
            speed_cap_mph: self.speed_cap_mph,
            set_speed_mph: self
                .model
                .as_ref()
                .is_some_and(ModelState::steers_only)
                .then_some(self.set_speed_mph),
            cameras: cameras.iter().map(|c| (*c).to_owned()).collect(),
        }
    }

    /// Closes the recording the evaluation started.
    fn stop_evaluation_recording(&mut self, e: &LiveEval, out: &mut Vec<Command>) {
        if e.recorded && matches!(self.recording, Recording::On { .. } | Recording::Starting) {
            self.recording = Recording::Off;
            out.push(Command::StopRecording);
        }
    }

    /// Opens the last failed evaluation's recording in review, at the failing frame.
    pub(crate) fn review_failure(&mut self, out: &mut Vec<Command>) {
        if !matches!(self.recording, Recording::Off) {
            self.say("stop recording first (r), then review");
            return;
        }
        match self.failed_eval.clone() {
            Some((path, frame)) => out.push(Command::OpenSession { path, frame }),
            None => self.say("no failed evaluation to review (e evaluates the loaded model)"),
        }
    }
}
