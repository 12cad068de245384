//! The review screen in the one loop: when the app opens review on a session, the loop starts
//! that session's desk (journal, frame loader, predictor); when it closes, the desk's threads
//! stop. The simulator pauses meanwhile (the app asks the link), and the drive screen's threads
//! go on serving the one loop, so nothing queues up behind review. `pitwall review SESSION` runs
//! the same loop with review alone and no simulator; leaving review leaves the program.

use std::io::IsTerminal as _;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::channel;
use std::time::Instant;

use anyhow::{Context as _, bail};
use ratatui::Terminal;
use ratatui::backend::Backend;

use super::runner::{Loop, Parts};
use super::{Inputs, Trace};
use crate::input::keymap::Keymap;
use crate::recording::reader::Session;
use crate::tui::app::{AfterReview, App};
use crate::tui::event::{Event, EventSender, Notice, WorkspaceEvent};
use crate::tui::review::ReviewApp;
use crate::tui::review::desk::ReviewDesk;
use crate::tui::screen::Screen;
use crate::tui::widgets::camera::CameraPane;

/// What `pitwall review` was asked for.
#[derive(Debug, Clone)]
pub struct ReviewOptions {
    /// The session folder.
    pub session: PathBuf,
    /// A model whose predictions to plot.
    pub model: Option<PathBuf>,
    /// `--keymap`.
    pub keymap: Option<String>,
}

/// Runs the review screen until the user quits.
pub fn run_review(options: &ReviewOptions) -> anyhow::Result<()> {
    // Bad input is reported first, with or without a terminal.
    let keymap = Keymap::for_user(options.keymap.clone())?;
    let session = Session::open(&options.session)?;
    if session.frames.is_empty() {
        bail!("{}: the session has no frames", options.session.display());
    }
    if !std::io::stdout().is_terminal() || !std::io::stdin().is_terminal() {
        bail!(
            "the review screen needs a terminal; `pitwall info` and `pitwall export` work headless"
        );
    }
    let mut terminal = crate::tui::terminal::enter().context("cannot set up the terminal")?;
    let result =
        review(&mut terminal, session, keymap, options.model.clone(), Inputs::Devices, 0, None)
            .map(drop);
    crate::tui::terminal::restore();
    result
}

/// Runs the review screen on `terminal`, from frame `start`, until the user (or the script of
/// `inputs`) quits; returns the final state. `trace`, when given, records keys and draws.
pub fn review<B: Backend + Send>(
    terminal: &mut Terminal<B>,
    session: Session,
    keymap: Keymap,
    model: Option<PathBuf>,
    inputs: Inputs,
    start: usize,
    trace: Option<&mut Trace>,
) -> anyhow::Result<ReviewApp>
where
    B::Error: Send + Sync + 'static,
{
    let (tx, rx) = channel();
    let events = EventSender::new(tx, Instant::now());
    let workspace = session.dir.parent().map_or_else(|| PathBuf::from("."), PathBuf::from);
    let mut app = App::new(keymap, 0.0, 0.0);
    app.after_review = AfterReview::Quit;
    let opened = WorkspaceEvent::SessionOpened { session: Arc::new(session), frame: start };
    let first = app.update(0.0, Event::Workspace(opened));
    let parts = Parts {
        link: None,
        session_info: None,
        workspace,
        model,
        track: String::new(),
        sync: crate::recording::SyncPolicy::default(),
    };
    let app = Loop::run(
        terminal,
        app,
        parts,
        CameraPane::halfblocks(),
        inputs,
        (events, rx),
        first,
        trace,
    )?;
    match app.screen {
        Screen::Review(review) => Ok(*review),
        other => bail!("the review screen closed into the {} screen", other.name()),
    }
}

impl Loop {
    pub(super) fn start_review(&mut self, session: Arc<Session>) {
        if let Some(old) = self.desk.take() {
            old.close();
        }
        match ReviewDesk::open(session, self.model.clone(), self.events.clone()) {
            Ok(desk) => self.desk = Some(desk),
            Err(e) => self.tell(Notice::error(format!("cannot start review's loader: {e}"))),
        }
    }
}
