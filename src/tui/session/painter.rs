//! The terminal's own thread ("painter"): the loop draws each screen into a buffer and hands it
//! over; the painter writes what changed to the terminal. A terminal that is slow to take its
//! output (a congested SSH link, a tmux pane in copy mode, a paused terminal) then delays the
//! picture only: the loop goes on taking keys and sending them to the simulator meanwhile.
//!
//! The hand-over holds one screen. A screen drawn while the painter is still writing the one
//! before replaces the one waiting, if any, so a slow terminal skips to the newest screen
//! instead of falling behind; the last screen handed over is always written before the
//! painter stops. Anything else written to the terminal while the loop runs (asking it for key
//! releases) is handed over too and written between two screens, since bytes written from
//! another thread could land in the middle of an escape sequence of a screen.

use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::thread::{Scope, ScopedJoinHandle};
use std::time::Instant;

use ratatui::Terminal;
use ratatui::backend::Backend;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;

/// What the painter did, for the loop's trace.
#[derive(Debug, Default, Clone)]
pub(crate) struct PaintLog {
    /// Every write to the terminal: when it finished (seconds on the events' clock) and how
    /// long it took, seconds.
    pub paints: Vec<(f64, f64)>,
    /// Screens replaced by a newer one before they were written.
    pub skipped: u64,
}

/// Something written to the terminal between two screens; it reports its own failure.
pub(crate) type TerminalJob = Box<dyn FnOnce() + Send>;

/// The loop's side of the hand-over.
pub(crate) struct Painter {
    shared: Arc<Shared>,
}

struct Shared {
    mailbox: Mutex<Mailbox>,
    wake: Condvar,
}

#[derive(Default)]
struct Mailbox {
    /// The screen waiting to be written.
    next: Option<Buffer>,
    /// What to write before it, in order.
    jobs: Vec<TerminalJob>,
    /// A buffer the painter is done with, for the loop's next screen.
    spare: Option<Buffer>,
    closing: bool,
    /// Why the painter stopped, if the terminal failed.
    failed: Option<String>,
    log: Option<PaintLog>,
}

impl Painter {
    /// Starts the painter on `terminal` within `scope`. With `log`, it records its writes there
    /// (whose vectors the caller sizes, so that a long run's log grows no memory), timed on the
    /// clock that starts at `origin`.
    pub(crate) fn spawn<'scope, 'env, B>(
        scope: &'scope Scope<'scope, 'env>,
        terminal: &'env mut Terminal<B>,
        origin: Instant,
        log: Option<PaintLog>,
    ) -> std::io::Result<(Self, ScopedJoinHandle<'scope, anyhow::Result<()>>)>
    where
        B: Backend + Send,
        B::Error: Send + Sync + 'static,
    {
        let shared = Arc::new(Shared {
            mailbox: Mutex::new(Mailbox { log, ..Mailbox::default() }),
            wake: Condvar::new(),
        });
        let theirs = shared.clone();
        let handle =
            std::thread::Builder::new().name("painter".into()).spawn_scoped(scope, move || {
                let result = paint(terminal, &theirs, origin);
                if let Err(e) = &result {
                    theirs.lock().failed = Some(format!("{e:#}"));
                }
                result
            })?;
        Ok((Self { shared }, handle))
    }

    /// A blank buffer of `area` to draw the next screen into.
    pub(crate) fn buffer(&self, area: Rect) -> Buffer {
        match self.shared.lock().spare.take() {
            Some(mut spare) if spare.area == area => {
                spare.reset();
                spare
            }
            _ => Buffer::empty(area),
        }
    }

    /// Hands `screen` to the painter, in place of any screen still waiting. Fails once the
    /// terminal has failed, with the reason.
    pub(crate) fn submit(&self, screen: Buffer) -> anyhow::Result<()> {
        let mut mailbox = self.shared.lock();
        if let Some(reason) = &mailbox.failed {
            anyhow::bail!("cannot draw on the terminal: {reason}");
        }
        if let Some(replaced) = mailbox.next.replace(screen) {
            mailbox.spare = Some(replaced);
            if let Some(log) = &mut mailbox.log {
                log.skipped += 1;
            }
        }
        drop(mailbox);
        self.shared.wake.notify_one();
        Ok(())
    }

    /// Has the painter run `job` before it writes the next screen (or stops).
    pub(crate) fn between_screens(&self, job: TerminalJob) {
        self.shared.lock().jobs.push(job);
        self.shared.wake.notify_one();
    }

    /// Asks the painter to write the screen waiting, if any, and stop; waits for its thread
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

impl Drop for Painter {
    /// The painter stops when the loop's side goes, however it goes: the scope around the loop
    /// waits for the painter's thread, so a loop that returned early or panicked would
    /// otherwise wait for it forever.
    fn drop(&mut self) {
        self.shared.lock().closing = true;
        self.shared.wake.notify_one();
    }
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Mailbox> {
        // The mailbox holds buffers and counters only: a panic elsewhere leaves it whole.
        self.mailbox.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// The painter's thread: writes each screen handed over until asked to stop.
fn paint<B>(terminal: &mut Terminal<B>, shared: &Shared, origin: Instant) -> anyhow::Result<()>
where
    B: Backend,
    B::Error: Send + Sync + 'static,
{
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
        let Some(mut screen) = next else {
            if closing {
                return Ok(());
            }
            continue;
        };
        let started = Instant::now();
        terminal.draw(|frame| {
            let target = frame.buffer_mut();
            if target.area == screen.area {
                // The terminal's blank buffer comes back in exchange, ready for the loop.
                std::mem::swap(target, &mut screen);
            } else {
                // The terminal was resized since the loop drew: what fits now, until the loop
                // draws at the new size (the resize reaches it as an event).
                copy_overlap(&screen, target);
            }
        })?;
        let seconds = started.elapsed().as_secs_f64();
        let mut mailbox = shared.lock();
        if let Some(log) = &mut mailbox.log {
            log.paints.push((origin.elapsed().as_secs_f64(), seconds));
        }
        mailbox.spare = Some(screen);
    }
}

/// Copies the cells of `from` that lie inside `to`'s area.
fn copy_overlap(from: &Buffer, to: &mut Buffer) {
    let overlap = from.area.intersection(to.area);
    for y in overlap.top()..overlap.bottom() {
        for x in overlap.left()..overlap.right() {
            to[(x, y)] = from[(x, y)].clone();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::backend::TestBackend;

    fn screen(area: Rect, text: &str) -> Buffer {
        let mut buffer = Buffer::empty(area);
        buffer.set_string(0, 0, text, ratatui::style::Style::default());
        buffer
    }

    #[test]
    fn the_last_screen_handed_over_is_on_the_terminal_when_the_painter_stops() {
        let mut terminal = Terminal::new(TestBackend::new(20, 3)).unwrap();
        let area = Rect::new(0, 0, 20, 3);
        let log = std::thread::scope(|scope| {
            let (painter, handle) =
                Painter::spawn(scope, &mut terminal, Instant::now(), Some(PaintLog::default()))
                    .unwrap();
            for n in 0..50 {
                painter.submit(screen(area, &format!("screen {n}"))).unwrap();
            }
            painter.finish(handle).unwrap().unwrap()
        });
        terminal.backend().assert_buffer_lines(["screen 49           ", "", ""]);
        assert_eq!(log.paints.len() as u64 + log.skipped, 50, "each screen written or skipped");
        assert!(!log.paints.is_empty());
    }

    #[test]
    fn jobs_run_once_each_in_order_on_the_painter_thread_even_with_no_screen_after_them() {
        let mut terminal = Terminal::new(TestBackend::new(8, 2)).unwrap();
        let ran = Arc::new(Mutex::new(Vec::new()));
        std::thread::scope(|scope| {
            let (painter, handle) =
                Painter::spawn(scope, &mut terminal, Instant::now(), None).unwrap();
            painter.submit(screen(Rect::new(0, 0, 8, 2), "drawn")).unwrap();
            for n in 0..3 {
                let ran = ran.clone();
                painter.between_screens(Box::new(move || {
                    let thread = std::thread::current().name().map(str::to_owned);
                    ran.lock().unwrap().push((n, thread));
                }));
            }
            painter.finish(handle).unwrap();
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
                        Painter::spawn(scope, &mut terminal, Instant::now(), None).unwrap();
                    painter.submit(screen(Rect::new(0, 0, 8, 2), "drawn")).unwrap();
                    panic!("the loop failed");
                });
            }));
            let _ = done.send(unwound.is_err());
        });
        let unwound = finished.recv_timeout(std::time::Duration::from_secs(30));
        assert_eq!(unwound, Ok(true), "the panic came through the scope, which did not wait");
    }

    #[test]
    fn a_screen_of_another_size_is_written_where_it_fits() {
        let mut from = screen(Rect::new(0, 0, 6, 2), "abcdef");
        from.set_string(0, 1, "ghijkl", ratatui::style::Style::default());
        let mut to = Buffer::empty(Rect::new(0, 0, 4, 3));
        copy_overlap(&from, &mut to);
        assert_eq!(to, Buffer::with_lines(["abcd", "ghij", "    "]));
    }

    #[test]
    fn a_spare_buffer_comes_back_blank_and_only_at_the_size_asked_for() {
        let mut terminal = Terminal::new(TestBackend::new(8, 2)).unwrap();
        let area = Rect::new(0, 0, 8, 2);
        std::thread::scope(|scope| {
            let (painter, handle) =
                Painter::spawn(scope, &mut terminal, Instant::now(), None).unwrap();
            painter.submit(screen(area, "drawn")).unwrap();
            assert!(painter.finish(handle).unwrap().is_none(), "no log unless traced");
            assert_eq!(painter.buffer(area), Buffer::empty(area));
            let other = Rect::new(0, 0, 3, 3);
            assert_eq!(painter.buffer(other).area, other);
        });
    }
}
