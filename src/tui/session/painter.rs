//! The terminal's own thread ("painter"): after each change that shows, the loop hands over a
//! snapshot of the state, and the painter draws the screen from it and writes what changed to
//! the terminal. The loop's own share of a screen is taking the snapshot, so a key never waits
//! for a screen to be drawn, nor for a terminal slow to take its output (a congested SSH link,
//! a tmux pane in copy mode, a paused terminal): that delays the picture only.
//!
//! The hand-over holds one snapshot. One handed over while the painter is still busy with the
//! one before replaces the one waiting, if any, so a slow terminal skips to the newest screen
//! instead of falling behind; the last snapshot handed over is always drawn before the painter
//! stops. Anything else written to the terminal while the loop runs (asking it for key
//! releases) is handed over too and written between two screens, since bytes written from
//! another thread could land in the middle of an escape sequence of a screen.
//!
//! The painter knows nothing of the screens: it is given the function that draws one from a
//! snapshot, with the caches that function keeps (the camera's encoded image) moved onto its
//! thread. A snapshot it is done with goes back to the loop to be freed there, by the thread
//! that made it: freed on the painter's thread, the snapshots' many small blocks went back to
//! the allocator from the wrong thread, and a 30-minute soak saw the hand-over's 99th
//! percentile creep from 0.07 to 0.2 ms.

use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::thread::{Scope, ScopedJoinHandle};
use std::time::Instant;

use ratatui::Terminal;
use ratatui::backend::Backend;
use ratatui::buffer::Buffer;

use super::trace::thread_cpu_seconds;

/// What the painter did, for the loop's trace. Its vectors are the caller's, sized for the run,
/// so that a long run's log grows no memory.
#[derive(Debug, Default, Clone)]
pub(crate) struct PaintLog {
    /// Every screen drawn from a snapshot: when the drawing finished (seconds on the events'
    /// clock) and how long it took, seconds.
    pub renders: Vec<(f64, f64)>,
    /// The same drawings' CPU time on the painter's thread, where the OS keeps the count.
    pub render_cpu: Vec<(f64, f64)>,
    /// Every write of a drawn screen to the terminal: when it finished and how long it took.
    pub paints: Vec<(f64, f64)>,
    /// With `every_screen`, each screen on the terminal: its number (as [`Painter::submit`]
    /// returned it) and when its write finished.
    pub shown: Vec<(u64, f64)>,
    /// Whether to fill `shown` (a long run leaves it out).
    pub every_screen: bool,
    /// Snapshots replaced by a newer one before they were drawn.
    pub skipped: u64,
}

/// Something written to the terminal between two screens; it reports its own failure.
pub(crate) type TerminalJob = Box<dyn FnOnce() + Send>;

/// The loop's side of the hand-over, for snapshots of type `S`.
pub(crate) struct Painter<S> {
    shared: Arc<Shared<S>>,
}

struct Shared<S> {
    mailbox: Mutex<Mailbox<S>>,
    wake: Condvar,
}

struct Mailbox<S> {
    /// The snapshot waiting to be drawn, and its number.
    next: Option<(u64, Box<S>)>,
    /// Snapshots handed over so far.
    submitted: u64,
    /// The snapshot last drawn, for the loop to free.
    spent: Option<Box<S>>,
    /// What to write before it, in order.
    jobs: Vec<TerminalJob>,
    /// How long the painter's last screen took to draw and write, seconds, until the loop
    /// takes it.
    last_screen_s: Option<f64>,
    closing: bool,
    /// Why the painter stopped, if the terminal failed.
    failed: Option<String>,
    log: Option<PaintLog>,
}

impl<S: Send> Painter<S> {
    /// Starts the painter on `terminal` within `scope`, drawing each snapshot with `draw`. With
    /// `log`, it records what it did there, timed on the clock that starts at `origin`.
    pub(crate) fn spawn<'scope, 'env, B, D>(
        scope: &'scope Scope<'scope, 'env>,
        terminal: &'env mut Terminal<B>,
        draw: D,
        origin: Instant,
        log: Option<PaintLog>,
    ) -> std::io::Result<(Self, ScopedJoinHandle<'scope, anyhow::Result<()>>)>
    where
        B: Backend + Send,
        B::Error: Send + Sync + 'static,
        D: FnMut(&S, &mut Buffer) + Send + 'scope,
        S: 'scope,
    {
        let shared = Arc::new(Shared {
            mailbox: Mutex::new(Mailbox {
                next: None,
                submitted: 0,
                spent: None,
                jobs: Vec::new(),
                last_screen_s: None,
                closing: false,
                failed: None,
                log,
            }),
            wake: Condvar::new(),
        });
        let theirs = shared.clone();
        let handle =
            std::thread::Builder::new().name("painter".into()).spawn_scoped(scope, move || {
                let result = paint(terminal, draw, &theirs, origin);
                if let Err(e) = &result {
                    theirs.lock().failed = Some(format!("{e:#}"));
                }
                result
            })?;
        Ok((Self { shared }, handle))
    }

    /// Hands `snapshot` to the painter, in place of any snapshot still waiting; returns its
    /// number (counting from 0) and, if the painter finished a screen since the last call, how
    /// long that screen took to draw and write, seconds. Fails once the terminal has failed,
    /// with the reason.
    pub(crate) fn submit(&self, snapshot: Box<S>) -> anyhow::Result<(u64, Option<f64>)> {
        let mut mailbox = self.shared.lock();
        if let Some(reason) = &mailbox.failed {
            anyhow::bail!("cannot draw on the terminal: {reason}");
        }
        let number = mailbox.submitted;
        mailbox.submitted += 1;
        let replaced = mailbox.next.replace((number, snapshot));
        if let (Some(_), Some(log)) = (&replaced, &mut mailbox.log) {
            log.skipped += 1;
        }
        let last_screen_s = mailbox.last_screen_s.take();
        let spent = mailbox.spent.take();
        drop(mailbox);
        self.shared.wake.notify_one();
        // Freed here, outside the lock.
        drop((replaced, spent));
        Ok((number, last_screen_s))
    }

    /// Has the painter run `job` before it writes the next screen (or stops).
    pub(crate) fn between_screens(&self, job: TerminalJob) {
        self.shared.lock().jobs.push(job);
        self.shared.wake.notify_one();
    }

    /// Asks the painter to draw the snapshot waiting, if any, and stop; waits for its thread
    /// and returns what it logged, or why the terminal failed.
    pub(crate) fn finish(
        &self,
        handle: ScopedJoinHandle<'_, anyhow::Result<()>>,
    ) -> anyhow::Result<Option<PaintLog>> {
        self.shared.lock().closing = true;
        self.shared.wake.notify_one();
        match handle.join() {
            Ok(result) => result?,
            Err(panic) => std::panic::resume_unwind(panic),
        }
        Ok(self.shared.lock().log.take())
    }
}

impl<S> Drop for Painter<S> {
    /// The painter stops when the loop's side goes, however it goes: the scope around the loop
    /// waits for the painter's thread, so a loop that returned early or panicked would
    /// otherwise wait for it forever.
    fn drop(&mut self) {
        self.shared.lock().closing = true;
        self.shared.wake.notify_one();
    }
}

impl<S> Shared<S> {
    fn lock(&self) -> MutexGuard<'_, Mailbox<S>> {
        // The mailbox holds snapshots, jobs and counters, each replaced whole: a panic
        // elsewhere leaves it consistent.
        self.mailbox.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// The painter's thread: draws and writes each snapshot handed over until asked to stop.
fn paint<S, B, D>(
    terminal: &mut Terminal<B>,
    mut draw: D,
    shared: &Shared<S>,
    origin: Instant,
) -> anyhow::Result<()>
where
    B: Backend,
    B::Error: Send + Sync + 'static,
    D: FnMut(&S, &mut Buffer),
{
    let traced = shared.lock().log.is_some();
    loop {
        let (jobs, next, closing) = {
            let mut mailbox = shared.lock();
            while mailbox.next.is_none() && mailbox.jobs.is_empty() && !mailbox.closing {
                mailbox = shared.wake.wait(mailbox).unwrap_or_else(PoisonError::into_inner);
            }
            (std::mem::take(&mut mailbox.jobs), mailbox.next.take(), mailbox.closing)
        };
        for job in jobs {
            job();
        }
        let Some((number, snapshot)) = next else {
            if closing {
                return Ok(());
            }
            continue;
        };
        let started = Instant::now();
        let mut drawn = (0.0, None);
        // Drawn at the terminal's size as it is now: a resize shows in the next screen.
        terminal.draw(|frame| {
            let cpu = traced.then(thread_cpu_seconds).flatten();
            let drawing = Instant::now();
            draw(&snapshot, frame.buffer_mut());
            let cpu = cpu.zip(traced.then(thread_cpu_seconds).flatten()).map(|(a, b)| b - a);
            drawn = (drawing.elapsed().as_secs_f64(), cpu);
        })?;
        let seconds = started.elapsed().as_secs_f64();
        let written = origin.elapsed().as_secs_f64();
        let mut mailbox = shared.lock();
        // The loop takes the spent snapshot at its next hand-over. One it has not taken yet (it
        // handed this one over while the one before was drawn, and none since) goes here.
        let earlier = mailbox.spent.replace(snapshot);
        mailbox.last_screen_s = Some(seconds);
        if let Some(log) = &mut mailbox.log {
            let (render_s, render_cpu) = drawn;
            let rendered = written - (seconds - render_s);
            log.renders.push((rendered, render_s));
            if let Some(cpu) = render_cpu {
                log.render_cpu.push((rendered, cpu));
            }
            log.paints.push((written, seconds - render_s));
            if log.every_screen {
                log.shown.push((number, written));
            }
        }
        drop(mailbox);
        drop(earlier);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::backend::TestBackend;

    /// Draws a snapshot that is a line of text.
    fn text(snapshot: &String, buf: &mut Buffer) {
        buf.set_string(0, 0, snapshot, ratatui::style::Style::default());
    }

    #[test]
    fn the_last_snapshot_handed_over_is_on_the_terminal_when_the_painter_stops() {
        let mut terminal = Terminal::new(TestBackend::new(20, 3)).unwrap();
        let log = PaintLog { every_screen: true, ..PaintLog::default() };
        let log = std::thread::scope(|scope| {
            let (painter, handle) =
                Painter::spawn(scope, &mut terminal, text, Instant::now(), Some(log)).unwrap();
            for n in 0..50 {
                let (number, _) = painter.submit(Box::new(format!("screen {n}"))).unwrap();
                assert_eq!(number, n);
            }
            painter.finish(handle).unwrap().unwrap()
        });
        terminal.backend().assert_buffer_lines(["screen 49           ", "", ""]);
        assert_eq!(log.paints.len() as u64 + log.skipped, 50, "each drawn or skipped");
        assert_eq!(log.renders.len(), log.paints.len());
        assert_eq!(log.shown.len(), log.paints.len());
        assert_eq!(log.shown.last().map(|s| s.0), Some(49));
        assert!(log.shown.windows(2).all(|w| w[0].0 < w[1].0 && w[0].1 <= w[1].1), "in order");
    }

    #[test]
    fn the_loop_hears_how_long_each_finished_screen_took_once() {
        let mut terminal = Terminal::new(TestBackend::new(8, 2)).unwrap();
        std::thread::scope(|scope| {
            let (painter, handle) =
                Painter::spawn(scope, &mut terminal, text, Instant::now(), None).unwrap();
            assert_eq!(painter.submit(Box::new("one".into())).unwrap(), (0, None));
            let deadline = Instant::now() + std::time::Duration::from_secs(30);
            while painter.shared.lock().last_screen_s.is_none() {
                assert!(Instant::now() < deadline, "the painter never drew the screen");
                std::thread::yield_now();
            }
            let (_, took) = painter.submit(Box::new("two".into())).unwrap();
            assert!(took.is_some_and(|s| s > 0.0 && s < 30.0), "{took:?}");
            painter.finish(handle).unwrap();
        });
        terminal.backend().assert_buffer_lines(["two     ", ""]);
    }

    /// Which snapshot was freed on which thread, in order.
    type Frees = Arc<Mutex<Vec<(usize, Option<String>)>>>;

    /// A snapshot that notes which thread frees it.
    struct Noted(usize, Frees);

    impl Drop for Noted {
        fn drop(&mut self) {
            let thread = std::thread::current().name().map(str::to_owned);
            self.1.lock().unwrap().push((self.0, thread));
        }
    }

    #[test]
    fn a_drawn_snapshot_is_freed_by_the_thread_that_handed_it_over() {
        let mut terminal = Terminal::new(TestBackend::new(8, 2)).unwrap();
        let freed = Arc::new(Mutex::new(Vec::new()));
        let draw = |n: &Noted, buf: &mut Buffer| text(&n.0.to_string(), buf);
        std::thread::scope(|scope| {
            let (painter, handle) =
                Painter::spawn(scope, &mut terminal, draw, Instant::now(), None).unwrap();
            let hand_over = || {
                for n in 0..3 {
                    painter.submit(Box::new(Noted(n, freed.clone()))).unwrap();
                    let deadline = Instant::now() + std::time::Duration::from_secs(30);
                    while painter.shared.lock().spent.is_none() {
                        assert!(Instant::now() < deadline, "snapshot {n} never drawn");
                        std::thread::yield_now();
                    }
                }
            };
            std::thread::scope(|inner| {
                let handing = std::thread::Builder::new().name("handing".into());
                handing.spawn_scoped(inner, hand_over).unwrap().join().unwrap();
            });
            painter.finish(handle).unwrap();
        });
        terminal.backend().assert_buffer_lines(["2       ", ""]);
        let freed = freed.lock().unwrap();
        let handing = Some("handing".to_owned());
        assert_eq!(freed[..2], [(0, handing.clone()), (1, handing)], "{freed:?}");
    }

    #[test]
    fn a_screen_is_drawn_at_the_terminals_size_as_it_is_when_drawn() {
        let mut terminal = Terminal::new(TestBackend::new(8, 2)).unwrap();
        terminal.backend_mut().resize(5, 3);
        let sizes = Arc::new(Mutex::new(Vec::new()));
        let seen = sizes.clone();
        let draw = move |(): &(), buf: &mut Buffer| seen.lock().unwrap().push(buf.area);
        std::thread::scope(|scope| {
            let (painter, handle) =
                Painter::spawn(scope, &mut terminal, draw, Instant::now(), None).unwrap();
            painter.submit(Box::new(())).unwrap();
            painter.finish(handle).unwrap();
        });
        assert_eq!(*sizes.lock().unwrap(), [ratatui::layout::Rect::new(0, 0, 5, 3)]);
    }

    #[test]
    fn jobs_run_once_each_in_order_on_the_painter_thread_even_with_no_screen_after_them() {
        let mut terminal = Terminal::new(TestBackend::new(8, 2)).unwrap();
        let ran = Arc::new(Mutex::new(Vec::new()));
        std::thread::scope(|scope| {
            let (painter, handle) =
                Painter::spawn(scope, &mut terminal, text, Instant::now(), None).unwrap();
            painter.submit(Box::new("drawn".into())).unwrap();
            for n in 0..3 {
                let ran = ran.clone();
                painter.between_screens(Box::new(move || {
                    let thread = std::thread::current().name().map(str::to_owned);
                    ran.lock().unwrap().push((n, thread));
                }));
            }
            assert!(painter.finish(handle).unwrap().is_none(), "no log unless traced");
        });
        let painter = Some("painter".to_owned());
        assert_eq!(
            *ran.lock().unwrap(),
            [(0, painter.clone()), (1, painter.clone()), (2, painter)]
        );
    }

    #[test]
    fn the_painter_stops_when_its_loop_panics_instead_of_holding_the_scope_open() {
        // On a thread of its own, so that a scope left waiting fails the test instead of
        // hanging it.
        let (done, finished) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut terminal = Terminal::new(TestBackend::new(8, 2)).unwrap();
            let unwound = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                std::thread::scope(|scope| {
                    let (painter, _handle) =
                        Painter::spawn(scope, &mut terminal, text, Instant::now(), None).unwrap();
                    painter.submit(Box::new("drawn".into())).unwrap();
                    panic!("the loop failed");
                });
            }));
            let _ = done.send(unwound.is_err());
        });
        let unwound = finished.recv_timeout(std::time::Duration::from_secs(30));
        assert_eq!(unwound, Ok(true), "the panic came through the scope, which did not wait");
    }
}
