//! The real terminal: raw mode, the alternate screen, focus events and, when the terminal has
//! it, the kitty keyboard protocol; restored on every exit path, panics included.

use std::io::{Write as _, stdout};
use std::sync::atomic::{AtomicBool, Ordering};

use crossterm::event::{
    DisableFocusChange, EnableFocusChange, KeyboardEnhancementFlags, PopKeyboardEnhancementFlags,
    PushKeyboardEnhancementFlags,
};
use crossterm::terminal::{
    EnterAlternateScreen, LeaveAlternateScreen, disable_raw_mode, enable_raw_mode,
};
use crossterm::{cursor, execute};
use ratatui::Terminal;
use ratatui::backend::CrosstermBackend;

/// Whether the keyboard enhancement flags were pushed and must be popped.
static ENHANCED: AtomicBool = AtomicBool::new(false);
/// Whether the terminal is in raw mode on the alternate screen.
static ACTIVE: AtomicBool = AtomicBool::new(false);

/// The terminal type the drive screen draws on.
pub type Tty = Terminal<CrosstermBackend<std::io::Stdout>>;

/// Enters raw mode and the alternate screen, and makes a panic restore the terminal first.
pub fn enter() -> std::io::Result<Tty> {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        restore();
        previous(info);
    }));
    enable_raw_mode()?;
    ACTIVE.store(true, Ordering::SeqCst);
    execute!(stdout(), EnterAlternateScreen, EnableFocusChange, cursor::Hide)?;
    Terminal::new(CrosstermBackend::new(stdout()))
}

/// Asks for press, repeat and release events (the kitty keyboard protocol).
pub fn enable_key_releases() -> std::io::Result<()> {
    let flags = KeyboardEnhancementFlags::DISAMBIGUATE_ESCAPE_CODES
        | KeyboardEnhancementFlags::REPORT_EVENT_TYPES;
    execute!(stdout(), PushKeyboardEnhancementFlags(flags))?;
    ENHANCED.store(true, Ordering::SeqCst);
    Ok(())
}

/// Puts the terminal back as it was; safe to call more than once.
pub fn restore() {
    let mut out = stdout();
    if ENHANCED.swap(false, Ordering::SeqCst) {
        let _ = execute!(out, PopKeyboardEnhancementFlags);
    }
    if ACTIVE.swap(false, Ordering::SeqCst) {
        let _ = execute!(out, DisableFocusChange, LeaveAlternateScreen, cursor::Show);
        let _ = disable_raw_mode();
        let _ = out.flush();
    }
}
