//! The drive loop hands the terminal to the review screen and takes it back: the simulator
//! pauses, the terminal-input thread stops (review reads stdin itself), and driving resumes
//! where it was.

use ratatui::Terminal;
use ratatui::backend::Backend;

use super::{Inputs, Loop};
use crate::link::LinkCommand;
use crate::tui::app::App;

impl Loop {
    /// Pauses the simulator, runs the review screen on `path` with the terminal and stdin
    /// handed over, then resumes driving where it was.
    pub(super) fn review<B: Backend>(
        &mut self,
        terminal: &mut Terminal<B>,
        app: &mut App,
        path: &std::path::Path,
        frame: usize,
    ) where
        B::Error: Send + Sync + 'static,
    {
        self.link.send(LinkCommand::Pause(true));
        self.stop_input();
        let outcome = crate::recording::Session::open(path).map_err(anyhow::Error::from).and_then(
            |session| {
                crate::tui::review::review(
                    terminal,
                    session,
                    app.keymap.clone(),
                    self.model.clone(),
                    Inputs::Devices,
                    frame,
                    None,
                )
            },
        );
        match outcome {
            Ok(review) => app.say(format!(
                "back from review of {} (rev {})",
                path.display(),
                review.view.revision
            )),
            Err(e) => {
                app.say(format!("cannot review {}: {}", path.display(), crate::cli::one_line(&e)));
            }
        }
        let _ = terminal.clear();
        if let Err(e) = self.start_input() {
            app.say(format!("keyboard lost: {e}"));
        }
        self.link.send(LinkCommand::Pause(app.paused));
    }
}
