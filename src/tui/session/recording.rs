//! The drive loop's recording commands: start a session in the workspace, close it, and append
//! discard and bookmark edits to its journal.

use anyhow::Context as _;

use super::runner::Loop;
use crate::recording::clock::{self, Civil};
use crate::recording::journal::Journal;
use crate::recording::{Recorder, SessionInfo};
use crate::tui::event::{Event, Notice, WorkspaceEvent};
use crate::tui::recording_setup::RecordingSetup;

impl Loop {
    pub(super) fn start_recording(&mut self, setup: RecordingSetup) {
        let Some(template) = &self.session_info else {
            let failed = WorkspaceEvent::RecordingFailed("nothing to record here".into());
            self.events.send(Event::Workspace(failed));
            return;
        };
        let now = clock::now_unix_ms();
        let civil = Civil::from_unix_ms(now);
        let name = match &template.track {
            Some(track) => format!("{}_{track}", civil.stamp()),
            None => format!("{}_{}", civil.stamp(), template.simulator),
        };
        let dir = self.workspace.join(name);
        let info = SessionInfo {
            started_at: civil.rfc3339(),
            started_unix_ms: now,
            model: setup.model,
            speed_cap_mph: Some(setup.speed_cap_mph),
            set_speed_mph: setup.set_speed_mph,
            cameras: setup.cameras,
            ..template.clone()
        };
        let sink_events = self.events.clone();
        match Recorder::create_synced(
            &dir,
            &info,
            Box::new(move |e| {
                sink_events.send(Event::Recorder(e));
            }),
            self.sync,
        ) {
            Ok(recorder) => {
                // The session is new: its journal starts empty, and this loop alone appends to
                // it while recording (discards, bookmarks, intervention tags).
                let mut warnings = Vec::new();
                self.journal = Journal::load(&dir, &mut warnings).ok();
                self.recorder = Some(recorder);
                self.submitted = 0;
                self.events.send(Event::Workspace(WorkspaceEvent::RecordingStarted(dir)));
            }
            Err(e) => {
                self.events.send(Event::Workspace(WorkspaceEvent::RecordingFailed(format!(
                    "cannot start recording: {e}"
                ))));
            }
        }
    }

    pub(super) fn finish_recording(&mut self) {
        let Some(recorder) = self.recorder.take() else { return };
        let dir = recorder.dir().to_owned();
        match recorder.finish() {
            Err(e) => self.tell(Notice::error(format!("recording ended with an error: {e}"))),
            // Nothing arrived (no simulator connected, or stopped at once): leave no empty
            // session behind for review, training and the history to trip over.
            Ok(status) if status.frames == 0 => match std::fs::remove_dir_all(&dir) {
                Ok(()) => {
                    self.tell(Notice::info(format!(
                        "no frames recorded: removed {}",
                        dir.display()
                    )));
                }
                Err(e) => {
                    self.tell(Notice::warning(format!(
                        "no frames recorded in {}: {e}",
                        dir.display()
                    )));
                }
            },
            Ok(_) => {
                if let Err(e) = crate::eval::history::record_session(&self.workspace, &dir) {
                    self.tell(Notice::error(format!(
                        "{}: not recorded in the history: {e}",
                        dir.display()
                    )));
                }
            }
        }
    }

    pub(super) fn save_edit(&mut self, edit: crate::recording::edits::Edit) -> anyhow::Result<()> {
        let journal = self.journal.as_mut().context("no recording")?;
        edit.validate(self.submitted)?;
        journal.push(edit)?;
        Ok(())
    }
}
