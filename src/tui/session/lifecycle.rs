//! The loop's start and end: the painter's thread around it, the threads that feed its
//! channel, the first screen, and the shutdown that stops every worker and waits for those that
//! hold data.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;

use ratatui::Terminal;
use ratatui::backend::Backend;

use super::Inputs;
use super::painter::{PaintLog, Painter};
use super::runner::{Loop, Parts};
use super::trace::{Drawn, Trace};
use super::workspace_reader::WorkspaceReader;
use crate::tui::app::App;
use crate::tui::command::Command;
use crate::tui::event::{self, Event, EventSender, Stamped};
use crate::tui::review::render::ReviewPanes;
use crate::tui::widgets::camera::CameraPane;

impl Loop {
    /// Starts the threads, executes `first`, runs until the app quits, shuts down, and returns
    /// the final state. `trace`, when given, records what the loop did.
    #[expect(clippy::too_many_arguments, reason = "the loop's one entry, called from two places")]
    pub(crate) fn run<B: Backend + Send>(
        terminal: &mut Terminal<B>,
        app: App,
        parts: Parts,
        camera: CameraPane,
        inputs: Inputs,
        (events, rx): (EventSender, Receiver<Stamped>),
        first: Vec<Command>,
        mut trace: Option<&mut Trace>,
    ) -> anyhow::Result<App>
    where
        B::Error: Send + Sync + 'static,
    {
        let origin = events.origin();
        // The painter logs into the trace's own vectors, sized for the run.
        let log = trace.as_mut().map(|t| PaintLog {
            renders: std::mem::take(&mut t.redraws),
            render_cpu: std::mem::take(&mut t.redraw_cpu),
            paints: std::mem::take(&mut t.paints),
            shown: Vec::new(),
            every_screen: t.every_event,
            skipped: 0,
        });
        // The screens' caches (the camera's encoded image, review's) live on the painter's
        // thread, where the screens are drawn.
        let mut caches = (camera, ReviewPanes::default());
        let draw = move |app: &App, buf: &mut ratatui::buffer::Buffer| {
            super::runner::render(app, (&mut caches.0, &mut caches.1), buf);
        };
        std::thread::scope(|scope| {
            let (painter, painting) = Painter::spawn(scope, terminal, draw, origin, log)?;
            let reader = WorkspaceReader::spawn(parts.workspace.clone(), events.clone())?;
            let state = Self {
                link: parts.link,
                recorder: None,
                journal: None,
                submitted: 0,
                session_info: parts.session_info,
                reader,
                workspace: parts.workspace,
                sync: parts.sync,
                events: events.clone(),
                desk: None,
                painter,
                last_draw: None,
                input: None,
                model: parts.model,
                track: parts.track,
                trainer: None,
                trace: None,
                last_draw_span: (f64::NAN, f64::NAN),
                review_handed: Vec::new(),
                batch: (0.0, 0),
            };
            state.run_until_quit(app, inputs, (events, rx), first, trace, painting)
        })
    }

    /// [`Loop::run`] once the painter runs: everything but the terminal.
    fn run_until_quit(
        mut self,
        mut app: App,
        inputs: Inputs,
        (events, rx): (EventSender, Receiver<Stamped>),
        first: Vec<Command>,
        mut trace: Option<&mut Trace>,
        painting: std::thread::ScopedJoinHandle<'_, anyhow::Result<()>>,
    ) -> anyhow::Result<App> {
        let stop = Arc::new(AtomicBool::new(false));
        self.trace = trace.as_mut().map(|t| std::mem::take(*t));
        for command in first {
            self.execute(&app, command);
        }
        // The first frame goes out before anything that may wait on the terminal.
        let mut result = self.draw(&app).map(drop);
        if result.is_ok() {
            result = self.start_threads(inputs, &events, &stop);
        }
        if result.is_ok() {
            result = self.cycle(&mut app, &rx);
        }
        stop.store(true, Ordering::Relaxed);
        self.shut_down();
        // What the shutdown reported (a recording closed, an edit made just before quitting)
        // belongs in the final state too.
        for stamped in rx.try_iter() {
            if matches!(stamped.event, Event::Notice(_) | Event::Review(_)) {
                app.update(stamped.t, stamped.event);
            }
        }
        // The terminal's failure, if it failed, is already the loop's error.
        let painted = self.painter.finish(painting);
        let painted = painted.map(|log| {
            if let (Some(trace), Some(log)) = (&mut self.trace, log) {
                trace.redraws = log.renders;
                trace.redraw_cpu = log.render_cpu;
                trace.paints = log.paints;
                trace.paints_skipped = log.skipped;
                trace.draws = on_terminal(std::mem::take(&mut self.review_handed), &log.shown);
            }
        });
        result = result.and(painted);
        if let (Some(out), Some(recorded)) = (trace, self.trace.take()) {
            *out = recorded;
        }
        result.map(|()| app)
    }

    fn start_threads(
        &mut self,
        inputs: Inputs,
        events: &EventSender,
        stop: &Arc<AtomicBool>,
    ) -> anyhow::Result<()> {
        event::spawn_tick(events.clone(), stop.clone())?;
        match inputs {
            Inputs::Devices => {
                self.start_input()?;
                event::spawn_gamepad(events.clone(), stop.clone())?;
            }
            Inputs::Scripted(script) => event::spawn_script(script, events.clone())?,
        }
        Ok(())
    }

    fn start_input(&mut self) -> std::io::Result<()> {
        let stop = Arc::new(AtomicBool::new(false));
        let handle = event::spawn_terminal_input(self.events.clone(), stop.clone())?;
        self.input = Some((handle, stop));
        Ok(())
    }

    /// Stops every worker this loop started and waits for those that hold data: the training
    /// run (its checkpoint of the last epoch stays for --resume), the recorder, the review's.
    fn shut_down(&mut self) {
        if let Some(worker) = self.trainer.take() {
            worker.stop();
        }
        if let Some((handle, stop)) = self.input.take() {
            // It polls every 100 ms.
            stop.store(true, Ordering::Relaxed);
            let _ = handle.join();
        }
        self.finish_recording();
        if let Some(desk) = self.desk.take() {
            desk.close();
        }
    }
}

/// The review screens of `handed` (by number) that reached the terminal, as `shown` (numbers
/// and times, both in order) says, each timed when its write finished.
fn on_terminal(handed: Vec<(u64, Drawn)>, shown: &[(u64, f64)]) -> Vec<Drawn> {
    let mut shown = shown.iter().peekable();
    handed
        .into_iter()
        .filter_map(|(number, drawn)| {
            while shown.next_if(|(n, _)| *n < number).is_some() {}
            let &(_, t) = shown.next_if(|(n, _)| *n == number)?;
            Some(Drawn { t, ..drawn })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_review_screens_that_reached_the_terminal_are_kept_each_at_its_write() {
        let drawn = |cursor| Drawn { t: f64::NAN, cursor, image: false };
        // Screens 0, 2 and 5 were review screens; 2 was skipped, and 1, 3, 4 were others.
        let handed = vec![(0, drawn(10)), (2, drawn(12)), (5, drawn(15))];
        let shown = [(0, 0.5), (1, 0.6), (3, 0.8), (4, 0.9), (5, 1.0)];
        let kept = on_terminal(handed, &shown);
        let got: Vec<(usize, f64)> = kept.iter().map(|d| (d.cursor, d.t)).collect();
        assert_eq!(got, [(10, 0.5), (15, 1.0)]);
    }
}
