//! A terminal slow to take its output (SSH over a poor link, a paused pane) delays the picture
//! and never the expert's keys: the drive loop sends each key on to the simulator while the
//! painter thread is still writing the screen before.

mod common;

use std::time::Duration;

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use pitwall::tui::event::{Event, EventSender, Input};
use ratatui::Terminal;
use ratatui::backend::{Backend, ClearType, TestBackend, WindowSize};
use ratatui::buffer::Cell;
use ratatui::layout::{Position, Size};

/// How long the slow terminal takes to take each screen.
const PAINT: Duration = Duration::from_millis(150);

/// A test terminal that takes [`PAINT`] for every screen written to it.
struct SlowTerminal(TestBackend);

impl Backend for SlowTerminal {
    type Error = <TestBackend as Backend>::Error;

    fn draw<'a, I>(&mut self, content: I) -> Result<(), Self::Error>
    where
        I: Iterator<Item = (u16, u16, &'a Cell)>,
    {
        std::thread::sleep(PAINT);
        self.0.draw(content)
    }
    fn hide_cursor(&mut self) -> Result<(), Self::Error> {
        self.0.hide_cursor()
    }
    fn show_cursor(&mut self) -> Result<(), Self::Error> {
        self.0.show_cursor()
    }
    fn get_cursor_position(&mut self) -> Result<Position, Self::Error> {
        self.0.get_cursor_position()
    }
    fn set_cursor_position<P: Into<Position>>(&mut self, position: P) -> Result<(), Self::Error> {
        self.0.set_cursor_position(position)
    }
    fn clear(&mut self) -> Result<(), Self::Error> {
        self.0.clear()
    }
    fn clear_region(&mut self, clear_type: ClearType) -> Result<(), Self::Error> {
        self.0.clear_region(clear_type)
    }
    fn size(&self) -> Result<Size, Self::Error> {
        self.0.size()
    }
    fn window_size(&mut self) -> Result<WindowSize, Self::Error> {
        self.0.window_size()
    }
    fn flush(&mut self) -> Result<(), Self::Error> {
        self.0.flush()
    }
}

#[test]
fn keys_reach_the_simulator_while_a_slow_terminal_is_still_taking_the_screen() {
    let workspace = tempfile::tempdir().unwrap();
    let script = Box::new(move |events: EventSender| {
        let key = |c| Event::Input(Input::Key(KeyEvent::new(c, KeyModifiers::NONE)));
        // The simulator connects and its frames start the redraws.
        std::thread::sleep(Duration::from_secs(1));
        for i in 0..40 {
            events.send(key(if i % 2 == 0 { KeyCode::Left } else { KeyCode::Right }));
            std::thread::sleep(Duration::from_millis(37));
        }
        events.send(key(KeyCode::Char('q')));
    });
    let mut terminal = Terminal::new(SlowTerminal(TestBackend::new(100, 30))).unwrap();
    let (_, trace) = common::drive_scripted(&mut terminal, workspace.path(), script);

    let paint = PAINT.as_secs_f64();
    assert!(trace.paints.len() >= 5, "the screen was written: {:?}", trace.paints);
    assert!(
        trace.paints.iter().all(|&(_, seconds)| seconds >= paint),
        "each write took the slow terminal's time: {:?}",
        trace.paints
    );
    assert!(trace.paints_skipped > 0, "the loop drew faster than the terminal took screens");
    // Each key stamped while a screen was being written, with at least a third of the write
    // still to go, was sent on before that write ended. (A key stamped in a write's last
    // moments may fairly reach the simulator after it on a loaded machine; a loop that waited
    // for the terminal would send every key after the write.)
    let margin = paint / 3.0;
    let mut during = 0;
    for key in &trace.key_waits {
        let Some(&(end, _)) = trace
            .paints
            .iter()
            .find(|&&(end, seconds)| end - seconds <= key.t && key.t < end - margin)
        else {
            continue;
        };
        during += 1;
        assert!(
            key.sent < end,
            "the key at {:.3} s went to the sim at {:.3} s, after the write ending at {end:.3} s",
            key.t,
            key.sent
        );
    }
    assert!(
        during >= 15,
        "many of the 40 keys came early in a write: {during} of {}",
        trace.key_waits.len()
    );
    // The last screen the loop drew is on the terminal: the drive screen, not a blank one.
    let screen = terminal.backend().0.buffer().clone();
    let text: String = screen.content().iter().map(Cell::symbol).collect();
    assert!(text.contains("center camera"), "the drive screen is on the terminal");
}
