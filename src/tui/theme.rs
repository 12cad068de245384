//! Colours and styles, in one place.

use ratatui::style::{Color, Modifier, Style};
use ratatui::text::Span;
use ratatui::widgets::Block;

/// A bordered panel titled ` title `, as every screen frames its parts.
pub fn panel(title: &str) -> Block<'_> {
    Block::bordered().border_style(BORDER).title(Span::styled(format!(" {title} "), TITLE))
}

/// Panel borders.
pub const BORDER: Style = Style::new().fg(Color::DarkGray);
/// Panel titles.
pub const TITLE: Style = Style::new().fg(Color::Cyan).add_modifier(Modifier::BOLD);
/// Labels beside values.
pub const LABEL: Style = Style::new().fg(Color::Gray);
/// Values.
pub const VALUE: Style = Style::new().fg(Color::White).add_modifier(Modifier::BOLD);
/// Something wrong.
pub const WARN: Style = Style::new().fg(Color::Yellow);
/// Something that passed.
pub const GOOD: Style = Style::new().fg(Color::Green);
/// Recording.
pub const REC: Style = Style::new().fg(Color::White).bg(Color::Red).add_modifier(Modifier::BOLD);
/// The highlighted row of a list.
pub const SELECTED: Style =
    Style::new().fg(Color::Black).bg(Color::Blue).add_modifier(Modifier::BOLD);
/// The expert's input in a gauge.
pub const EXPERT: Color = Color::Yellow;
/// The executed command in a gauge.
pub const EXECUTED: Color = Color::Green;

/// The big mode indicator.
pub fn mode(mode: super::control::Mode) -> Style {
    use super::control::Mode;
    let bg = match mode {
        Mode::Manual => Color::Green,
        Mode::Autonomous => Color::Blue,
        Mode::Intervening => Color::Red,
    };
    Style::new().fg(Color::Black).bg(bg).add_modifier(Modifier::BOLD)
}
/// A passed evaluation's verdict.
pub const PASS: Style = Style::new().fg(Color::Black).bg(Color::Green).add_modifier(Modifier::BOLD);
/// A failed evaluation's verdict.
pub const FAIL: Style = Style::new().fg(Color::White).bg(Color::Red).add_modifier(Modifier::BOLD);
