//! The drive loop's recording commands: start a session in the workspace, close it, and append
//! discard and bookmark edits to its journal.

use anyhow::Context as _;

use super::Loop;
use crate::recording::clock::{self, Civil};
use crate::recording::journal::Journal;
use crate::recording::{Recorder, SessionInfo};
use crate::tui::app::App;
use crate::tui::event::Event;
use crate::tui::recording_setup::RecordingSetup;

impl Loop {
    pub(super) fn start_recording(&mut self, setup: RecordingSetup) {
        let now = clock::now_unix_ms();
        let civil = Civil::from_unix_ms(now);
        let name = match &self.session_info.track {
            Some(track) => format!("{}_{track}", civil.stamp()),
            None => format!("{}_{}", civil.stamp(), self.session_info.simulator),
        };
        let dir = self.workspace.join(name);
        let info = SessionInfo {
            started_at: civil.rfc3339(),
            started_unix_ms: now,
            model: setup.model,
            speed_cap_mph: Some(setup.speed_cap_mph),
            set_speed_mph: setup.set_speed_mph,
            cameras: setup.cameras,
            ..self.session_info.clone()
        };
        let sink_events = self.events.clone();
        match Recorder::create(
            &dir,
            &info,
            Box::new(move |e| {
                sink_events.send(Event::Recorder(e));
            }),
        ) {
            Ok(recorder) => {
                self.recorder = Some(recorder);
                self.recording_dir = Some(dir.clone());
                self.submitted = 0;
                self.events.send(Event::RecordingStarted(dir));
            }
            Err(e) => {
                self.events.send(Event::RecordingError(format!("cannot start recording: {e}")));
            }
        }
    }

    pub(super) fn finish_recording(&mut self, app: &mut App) {
        let Some(recorder) = self.recorder.take() else { return };
        let dir = recorder.dir().to_owned();
        match recorder.finish() {
            Err(e) => app.say(format!("recording ended with an error: {e}")),
            // Nothing arrived (no simulator connected, or stopped at once): leave no empty
            // session behind for review, training and the history to trip over.
            Ok(status) if status.frames == 0 => match std::fs::remove_dir_all(&dir) {
                Ok(()) => app.say(format!("no frames recorded: removed {}", dir.display())),
                Err(e) => app.say(format!("no frames recorded in {}: {e}", dir.display())),
            },
            Ok(_) => {
                if let Err(e) = crate::eval::history::record_session(&self.workspace, &dir) {
                    app.say(format!("{}: not recorded in the history: {e}", dir.display()));
                }
            }
        }
    }

    pub(super) fn save_edit(&self, edit: crate::recording::edits::Edit) -> anyhow::Result<()> {
        let dir = self.recording_dir.as_ref().context("no recording")?;
        edit.validate(self.submitted)?;
        let mut warnings = Vec::new();
        let mut journal = Journal::load(dir, &mut warnings)?;
        journal.push(edit)?;
        Ok(())
    }
}
