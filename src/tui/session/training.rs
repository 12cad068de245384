//! The loop's training commands: start the "train" worker and evaluate a new model as the
//! last one was.

use std::path::PathBuf;

use super::runner::Loop;
use crate::tui::app::App;
use crate::tui::event::Event;
use crate::tui::training::compare::{self, CompareRequest};
use crate::tui::training::{TrainRequest, TrainUpdate, TrainWorker};

impl Loop {
    pub(super) fn start_training(&mut self, request: TrainRequest) {
        // The app starts one run at a time (it knows the run's phase from the worker's reports).
        let out = crate::workspace::new_model_path(&self.workspace);
        match TrainWorker::spawn(request, out, Some(self.workspace.clone()), self.events.clone()) {
            Ok(worker) => self.trainer = Some(worker),
            Err(e) => {
                let failed = TrainUpdate::Failed(format!("cannot start the train thread: {e}"));
                self.events.send(Event::Training(failed));
            }
        }
    }

    pub(super) fn compare(&mut self, app: &App, model: PathBuf) {
        let request = CompareRequest::like(
            model,
            app.train.previous_eval.as_ref(),
            &self.track,
            app.set_speed_mph,
            app.speed_cap_mph,
        );
        if let Err(e) = compare::spawn(request, self.events.clone()) {
            let failed = TrainUpdate::Compared(Err(format!("cannot start the eval thread: {e}")));
            self.events.send(Event::Training(failed));
        }
    }
}
