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

/// Every action with its keys and buttons, from the keymap itself: one column where it fits,
/// else two (descriptions cut to the column), so a small terminal still shows every key.
pub fn help(app: &App, area: Rect, buf: &mut Buffer) {
    let bindings: Vec<(Vec<String>, Vec<String>, &str)> = Action::ALL
        .iter()
        .filter_map(|&a| {
            let (keys, buttons) = app.keymap.bindings_of(a);
            (!keys.is_empty() || !buttons.is_empty()).then(|| (keys, buttons, a.describe()))
        })
        .collect();
    // Rows inside the frame, less the keymap line.
    let room = usize::from(area.height.saturating_sub(3));
    let two = bindings.len() > room;
    let rows = if two { bindings.len().div_ceil(2) } else { bindings.len() };
    let width = if two { area.width } else { 78 };
    let inner = popup(area, width, rows as u16 + 3, "help: keys and buttons", buf);
    let [body, foot] = Layout::vertical([Constraint::Min(1), Constraint::Length(1)]).areas(inner);
    // Two columns leave no room for the pad's buttons: the keys only, and a word about it.
    let key_width = if two { 10 } else { 22 };
    let lines: Vec<Line> = bindings
        .iter()
        .map(|(keys, buttons, describe)| {
            let mut bound = keys.join(" ");
            if !two && !buttons.is_empty() {
                bound = format!("{bound}  pad {}", buttons.join(" ").to_lowercase());
            }
            Line::from(vec![
                Span::styled(format!("{bound:<key_width$.key_width$} "), theme::VALUE),
                Span::styled(*describe, theme::LABEL),
            ])
        })
        .collect();
    let columns = if two { 2 } else { 1 };
    let cells = Layout::horizontal(vec![Constraint::Ratio(1, columns); columns as usize])
        .spacing(2)
        .split(body);
    for (cell, chunk) in cells.iter().zip(lines.chunks(rows.max(1))) {
        Paragraph::new(chunk.to_vec()).render(*cell, buf);
    }
    let mut keymap = format!("keymap: {}", app.keymap.sources.join(" + "));
    if two {
        keymap.push_str(" · a taller terminal also lists the gamepad buttons");
    }
    Line::styled(keymap, theme::LABEL).render(foot, buf);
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
    let Some((sessions, selected)) = &app.picker else { return };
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
