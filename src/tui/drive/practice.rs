//! Practice from a failure: `next_failure` picks one of the drive's edge excursions and
//! collisions (nearest ahead of the car first), `practice` puts the car back in the state it
//! had a few seconds before it, hands it to the model with the recording on, and the link
//! starts the stretch again after every try (past the failure, or in a collision) until
//! `practice` again stops. The expert takes over as on any drive; each try's frames are tagged
//! `practice-N` with the failure's number, so review and training can find them.

use crate::link::LinkCommand;
use crate::recording::edits::{Edit, FrameRange};
use crate::sim::practice::{Failure, STRETCH_PAST_M, Stretch, TryEnd, TryOutcome, practice_tag};
use crate::tui::app::{App, Recording};
use crate::tui::command::Command;
use crate::tui::control::Mode;
use crate::tui::practice::PracticeRun;

impl App {
    /// Numbers the frame's incidents and keeps them for the map and for practice.
    pub(crate) fn number_incidents(&mut self, incidents: &[crate::sim::race::Incident]) {
        for incident in incidents {
            if self.incidents.len() == crate::tui::app::MAP_INCIDENTS {
                self.incidents.pop_front();
            }
            self.failures_seen += 1;
            self.incidents.push_back(Failure { id: self.failures_seen, incident: *incident });
        }
    }

    /// Takes the workspace's past incidents on `track` (read when the simulator came up) as
    /// the oldest of the drive's: marks on the map, and failures to practise.
    pub(crate) fn past_incidents(&mut self, track: &str, incidents: &[crate::sim::race::Incident]) {
        let on_track =
            self.link.as_ref().and_then(|l| l.map.as_ref()).is_some_and(|m| m.name == track);
        if !on_track || incidents.is_empty() {
            return;
        }
        let live: Vec<Failure> = self.incidents.drain(..).collect();
        self.number_incidents(incidents);
        for failure in live {
            if self.incidents.len() == crate::tui::app::MAP_INCIDENTS {
                self.incidents.pop_front();
            }
            self.incidents.push_back(failure);
        }
        let practisable = incidents.iter().filter(|i| i.before.is_some()).count();
        self.say(format!(
            "{} incidents of past evaluations on {track} on the map (m); {practisable} to practise (n picks, P)",
            incidents.len()
        ));
    }

    /// Failures practice can start from (those with a state before them), nearest ahead of
    /// the car first.
    fn failures_ahead(&self) -> Vec<Failure> {
        let lap = self.link.as_ref().and_then(|l| l.lap_length_m).unwrap_or(f64::INFINITY);
        let car_s = self.last_frame.as_ref().and_then(|f| f.frame.truth).map_or(0.0, |t| t.s);
        let mut ahead: Vec<(f64, Failure)> = self
            .incidents
            .iter()
            .filter(|f| f.incident.before.is_some())
            .map(|f| ((f.incident.s_m - car_s).rem_euclid(lap), *f))
            .collect();
        ahead.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.id.cmp(&a.1.id)));
        ahead.into_iter().map(|(_, f)| f).collect()
    }

    /// `next_failure`: selects the next failure ahead of the selected one.
    pub(crate) fn next_failure(&mut self) {
        let ahead = self.failures_ahead();
        let next = match ahead.iter().position(|f| Some(f.id) == self.selected_failure) {
            Some(i) => ahead.get((i + 1) % ahead.len()),
            None => ahead.first(),
        };
        match next.copied() {
            Some(failure) => {
                self.selected_failure = Some(failure.id);
                self.say(format!("{}; P practises it", describe(&failure)));
            }
            None => self.say("no failure to practise yet: let the model drive, or evaluate (e)"),
        }
    }

    /// `practice`: starts practising the selected failure (else the latest), or stops.
    pub(crate) fn toggle_practice(&mut self, t: f64, out: &mut Vec<Command>) {
        if self.practice.is_some() {
            self.stop_practice(out);
            return;
        }
        let Some(lap_length) =
            self.link.as_ref().filter(|l| l.truth && l.controls_sim).and_then(|l| l.lap_length_m)
        else {
            self.say("practice needs the built-in simulator (it puts the car back)");
            return;
        };
        if self.model.is_none() {
            self.say(
                "no model loaded: practice hands the car to a model (pitwall drive --model FILE)",
            );
            return;
        }
        if self.evaluation.is_some() {
            self.say("an evaluation is running: e aborts it, then P practises");
            return;
        }
        // The picked failure, else (none picked, or it scrolled out of the kept ones) the latest.
        let practisable = || self.incidents.iter().rev().filter(|f| f.incident.before.is_some());
        let chosen = practisable()
            .find(|f| Some(f.id) == self.selected_failure)
            .or_else(|| practisable().next())
            .copied();
        let Some(stretch) = chosen.and_then(|f| Stretch::before(f, lap_length, STRETCH_PAST_M))
        else {
            self.say("no failure to practise yet: let the model drive, or evaluate (e)");
            return;
        };
        let started_recording = self.recording == Recording::Off;
        if started_recording {
            self.recording = Recording::Starting;
            out.push(Command::Link(LinkCommand::AllCameras(true)));
            out.push(Command::StartRecording(self.recording_setup(true)));
        }
        let commands = match self.control.mode {
            Mode::Manual => self.control.engage(t),
            Mode::Intervening => self.control.hand_back(t),
            Mode::Autonomous => Vec::new(),
        };
        self.send_control(commands, out);
        out.push(Command::Link(LinkCommand::Practice(Some(stretch))));
        self.say(format!(
            "practising {}: from {:.1} s before at {:.0} mph; P stops",
            describe(&stretch.failure),
            stretch.failure.incident.t_s - stretch.start.t_s,
            stretch.start.speed_mph()
        ));
        self.selected_failure = Some(stretch.failure.id);
        self.practice =
            Some(PracticeRun { stretch, started_recording, try_from: None, tries: 0, cleared: 0 });
    }

    /// Ends practice: the tries so far are tagged, the expert has the car (its speed held),
    /// and a recording practice started is closed.
    pub(crate) fn stop_practice(&mut self, out: &mut Vec<Command>) {
        self.tag_practice_try(out);
        let Some(run) = self.practice.take() else { return };
        out.push(Command::Link(LinkCommand::Practice(None)));
        let commands = self.control.disengage(Some(self.speed_mph()));
        self.send_control(commands, out);
        if run.started_recording
            && matches!(self.recording, Recording::On { .. } | Recording::Starting)
        {
            self.recording = Recording::Off;
            out.push(Command::StopRecording);
            out.push(Command::Link(LinkCommand::AllCameras(false)));
        }
        self.say(format!(
            "practice of #{} stopped: {} tries, {} cleared; frames tagged {}",
            run.stretch.failure.id,
            run.tries,
            run.cleared,
            practice_tag(run.stretch.failure.id)
        ));
    }

    /// Tags the recorded frames of the try in progress, up to the newest, `practice-N`; the
    /// next try's frames start after them.
    pub(crate) fn tag_practice_try(&mut self, out: &mut Vec<Command>) {
        let Recording::On { submitted, .. } = self.recording else { return };
        let Some(run) = &mut self.practice else { return };
        let n = submitted as usize;
        if let Some(from) = run.try_from.replace(n)
            && n > from
        {
            let tag = practice_tag(run.stretch.failure.id);
            out.push(Command::Edit(Edit::Tag { range: FrameRange::new(from, n), tag }));
        }
    }

    /// Before a frame is recorded: closes the tries the link ended (the frame is the next
    /// try's first) and gives the car back to the model for the next.
    pub(crate) fn practice_frame(&mut self, t: f64, tries: &[TryEnd], out: &mut Vec<Command>) {
        let Some(run) = &mut self.practice else { return };
        if run.try_from.is_none()
            && let Recording::On { submitted, .. } = self.recording
        {
            run.try_from = Some(submitted as usize);
        }
        let Some(last) = tries.last() else { return };
        run.tries += tries.len() as u32;
        run.cleared += tries.iter().filter(|e| e.outcome == TryOutcome::Cleared).count() as u32;
        let (cleared, total) = (run.cleared, run.tries);
        self.tag_practice_try(out);
        let how = match last.outcome {
            TryOutcome::Cleared => "cleared the stretch",
            TryOutcome::Collided => "collided",
            TryOutcome::Stalled => "stalled",
        };
        self.say(format!("try {}: {how} ({cleared} of {total} cleared); again", last.attempt));
        let commands = self.control.hand_back(t);
        self.send_control(commands, out);
    }
}

/// "#3: collision in lap 2 at 812 m (turn 3)".
fn describe(failure: &Failure) -> String {
    let i = &failure.incident;
    format!("#{}: {} in lap {} at {:.0} m ({})", failure.id, i.kind.name(), i.lap, i.s_m, i.segment)
}
