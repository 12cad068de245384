//! Pop-ups over the drive screen: the help generated from the keymap, and the gamepad
//! calibration view (raw against shaped values, live).

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Clear, Paragraph, Widget, Wrap};

use crate::input::Action;
use crate::input::gamepad::PadAxis;
use crate::tui::app::App;
use crate::tui::theme;
use crate::tui::widgets::gauge::DualGauge;
use crate::tui::widgets::text::wrap;

/// Clears a centered `width` x `height` box, frames it with `title`, and returns its inside.
pub fn popup(area: Rect, width: u16, height: u16, title: &str, buf: &mut Buffer) -> Rect {
    let w = width.min(area.width);
    let h = height.min(area.height);
    let r = Rect::new(area.x + (area.width - w) / 2, area.y + (area.height - h) / 2, w, h);
    Clear.render(r, buf);
    let block = Block::bordered()
        .border_style(theme::TITLE)
        .title(Span::styled(format!(" {title} "), theme::TITLE));
    let inner = block.inner(r);
    block.render(r, buf);
    inner
}

/// Every action with its keys and buttons, from the keymap itself, descriptions wrapped to the
/// width; where the terminal is too short for them all, the log's scroll keys scroll it.
pub fn help(app: &App, area: Rect, buf: &mut Buffer) {
    let with_pad = area.width >= 90;
    let entries: Vec<(String, &str)> = Action::ALL
        .iter()
        .filter_map(|&action| {
            let (keys, buttons) = app.keymap.bindings_of(action);
            if keys.is_empty() && buttons.is_empty() {
                return None;
            }
            let mut bound = keys.join(" ");
            if with_pad && !buttons.is_empty() {
                bound = format!("{bound}  pad {}", buttons.join(" ").to_lowercase());
            }
            Some((bound, action.describe()))
        })
        .collect();
    let mut foot = format!("keymap: {}", app.keymap.sources.join(" + "));
    if !with_pad {
        foot.push_str(" · a wider terminal lists the pad's buttons");
    }
    let keys = |a| app.keymap.bindings_of(a).0.join("/");
    let scroll_keys = format!("{} and {} scroll", keys(Action::LogOlder), keys(Action::LogNewer));
    let help = HelpList { title: "help: keys and buttons", entries, foot, scroll_keys };
    help.render(app.help_scroll, if with_pad { 26 } else { 14 }, area, buf);
}

/// A help popup: bindings and their descriptions, wrapped, scrolled by `scroll` lines when the
/// terminal is too short for all of them.
pub struct HelpList<'a> {
    /// The popup's title.
    pub title: &'a str,
    /// Keys (and buttons) with what they do.
    pub entries: Vec<(String, &'a str)>,
    /// The footer (the keymap's layers).
    pub foot: String,
    /// Which keys scroll, for the footer when it does not fit.
    pub scroll_keys: String,
}

impl HelpList<'_> {
    /// Draws it centered in `area`, `key_width` columns for the keys.
    pub fn render(self, scroll: usize, key_width: u16, area: Rect, buf: &mut Buffer) {
        let width = area.width.min(100);
        let text_width = usize::from(width.saturating_sub(key_width + 3));
        let mut lines: Vec<Line> = Vec::new();
        for (bound, describe) in &self.entries {
            let bound = wrap(bound, usize::from(key_width));
            let text = wrap(describe, text_width);
            for i in 0..bound.len().max(text.len()) {
                let k = bound.get(i).map_or("", String::as_str);
                let d = text.get(i).map_or("", String::as_str);
                lines.push(Line::from(vec![
                    Span::styled(format!("{k:<w$} ", w = usize::from(key_width)), theme::VALUE),
                    Span::styled(d.to_owned(), theme::LABEL),
                ]));
            }
        }
        let total = lines.len();
        // Rows for the list once the frame and a footer of up to two lines are taken.
        let room = usize::from(area.height.saturating_sub(4)).max(1);
        let mut foot = self.foot;
        if total > room {
            foot = format!("{} · {foot}", self.scroll_keys);
        }
        let foot_lines = wrap(&foot, usize::from(width.saturating_sub(2)));
        let foot_rows = foot_lines.len().min(2) as u16;
        let height = (total as u16 + 2 + foot_rows).min(area.height);
        let title = if total > room {
            let first = scroll.min(total - room) + 1;
            format!("{}, lines {first}-{} of {total}", self.title, (first + room - 1).min(total))
        } else {
            self.title.to_owned()
        };
        let inner = popup(area, width, height, &title, buf);
        let [body, foot_area] =
            Layout::vertical([Constraint::Min(1), Constraint::Length(foot_rows)]).areas(inner);
        let rows = usize::from(body.height);
        let first = scroll.min(total.saturating_sub(rows));
        Paragraph::new(lines.into_iter().skip(first).take(rows).collect::<Vec<_>>())
            .render(body, buf);
        let foot_lines: Vec<Line> =
            foot_lines.into_iter().take(2).map(|l| Line::styled(l, theme::LABEL)).collect();
        Paragraph::new(foot_lines).render(foot_area, buf);
    }
}

/// Raw and shaped values of the pad axes that drive.
pub fn calibration(app: &App, area: Rect, buf: &mut Buffer) {
    let inner = popup(area, 70, 12, "gamepad calibration", buf);
    let [head, rows, foot] =
        Layout::vertical([Constraint::Length(2), Constraint::Length(6), Constraint::Min(0)])
            .areas(inner);
    let pads = if app.pads.is_empty() {
        app.pad_error
            .clone()
            .unwrap_or_else(|| "no gamepad connected (plug one in: it is picked up at once)".into())
    } else {
        app.pads.iter().map(|(_, n)| n.as_str()).collect::<Vec<_>>().join(", ")
    };
    Paragraph::new(vec![
        Line::styled(pads, theme::VALUE),
        Line::styled("axis            raw      shaped", theme::LABEL),
    ])
    .render(head, buf);
    let a = &app.keymap.axes;
    let axes = [
        ("steering", a.steering, a.steering_shaping),
        ("throttle", a.throttle, a.throttle_shaping),
        ("brake", a.brake, a.brake_shaping),
    ];
    let split = Layout::vertical([Constraint::Length(2); 3]).split(rows);
    for (row, (name, axis, shaping)) in split.iter().zip(axes) {
        let raw = app.control.pad_raw.get(&axis).copied().unwrap_or(0.0);
        let shaped = shaping.shape(raw);
        let [label, gauge] =
            Layout::horizontal([Constraint::Length(32), Constraint::Min(4)]).areas(*row);
        Paragraph::new(Line::from(vec![
            Span::styled(format!("{name:<8} {:<13}", axis.name()), theme::LABEL),
            Span::styled(format!("{raw:+.2} → {shaped:+.2}"), theme::VALUE),
        ]))
        .render(label, buf);
        let lo =
            if matches!(axis, PadAxis::LeftTrigger | PadAxis::RightTrigger) { 0.0 } else { -1.0 };
        DualGauge { lo, hi: 1.0, executed: shaped, expert: Some(raw) }.render(gauge, buf);
    }
    let s = a.steering_shaping;
    Paragraph::new(format!(
        "steering: deadzone {:.2} saturation {:.2} expo {:.2}{}; edit [gamepad.shaping] in your keymap",
        s.deadzone, s.saturation, s.expo, if s.invert { " inverted" } else { "" }
    ))
    .style(theme::LABEL)
    .wrap(Wrap { trim: true })
    .render(foot, buf);
}

/// The workspace's sessions, to open one in review.
pub fn picker(app: &App, area: Rect, buf: &mut Buffer) {
    let crate::tui::screen::Screen::Picker(crate::tui::picker::Picker { sessions, selected }) =
        &app.screen
    else {
        return;
    };
    let height = (sessions.len() as u16 + 3).min(area.height.saturating_sub(2)).max(4);
    let inner = popup(area, 70, height, "review a session: up/down, enter; esc closes", buf);
    let rows = usize::from(inner.height);
    let first = selected.saturating_sub(rows.saturating_sub(1));
    let lines: Vec<Line> = sessions
        .iter()
        .enumerate()
        .skip(first)
        .take(rows)
        .map(|(i, s)| {
            let text = format!("{:<44.44} {:>7} frames  rev {}", s.name, s.frames, s.revision);
            let style = if i == *selected { theme::SELECTED } else { theme::LABEL };
            Line::styled(text, style)
        })
        .collect();
    Paragraph::new(lines).render(inner, buf);
}
