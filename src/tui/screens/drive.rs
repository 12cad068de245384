//! The drive screen.
//!
//! ```text
//! ┌ title: pitwall · simulator · mode · recording · fps ─────────────────────────┐
//! │ ┌ center camera ───────────────────┐ ████ MANUAL ████                        │
//! │ │                                  │ ┌ drive ─────────────────────────────┐ │
//! │ │        (camera image)            │ │ speed, cap, set speed              │ │
//! │ │                                  │ │ steer / throttle / brake gauges    │ │
//! │ └──────────────────────────────────┘ └────────────────────────────────────┘ │
//! │                                      ┌ laps ──────────────────────────────┐ │
//! │                                      │ current, last, best, avg 5, clean  │ │
//! │                                      └────────────────────────────────────┘ │
//! │ ┌ events ──────────────────────────────────────────────────────────────────┐│
//! └ status: link · input→sim · model · redraw · keyboard mode · ? help ─────────┘
//! ```

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget};

use crate::input::Action;
use crate::input::keyboard::KeyReporting;
use crate::link::DrivenBy;
use crate::tui::app::{App, Recording};
use crate::tui::control::Mode;
use crate::tui::live_eval::EvalProgress;
use crate::tui::theme;
use crate::tui::widgets::camera::CameraPane;
use crate::tui::widgets::gauge::DualGauge;
use crate::tui::widgets::text::wrap;

/// Draws the whole drive screen.
pub fn render(app: &App, camera: &mut CameraPane, area: Rect, buf: &mut Buffer) {
    // The side panel needs 16 rows; the event log takes what the camera does not need.
    let rows = area.height.saturating_sub(2);
    let body_height = (rows * 3 / 5).clamp(16, 24).min(rows.saturating_sub(4));
    let [title, body, log, status] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Length(body_height),
        Constraint::Min(4),
        Constraint::Length(1),
    ])
    .areas(area);
    render_title(app, title, buf);
    let side_width = if area.width >= 100 { 40 } else { 32 };
    let [cam, side] =
        Layout::horizontal([Constraint::Min(20), Constraint::Length(side_width)]).areas(body);
    render_camera(app, camera, cam, buf);
    render_side(app, side, buf);
    render_log(app, log, buf);
    render_status(app, status, buf);
    if matches!(app.screen, crate::tui::screen::Screen::Picker(_)) {
        super::overlays::picker(app, area, buf);
    } else if app.show_help {
        super::overlays::help(app, area, buf);
    } else if app.show_calibration {
        super::overlays::calibration(app, area, buf);
    } else if app.show_map {
        super::map::render(app, area, buf);
    }
}

fn mode_label(app: &App) -> &'static str {
    match app.control.mode {
        Mode::Manual => "MANUAL",
        Mode::Autonomous => "AUTONOMOUS",
        Mode::Intervening => "INTERVENING",
    }
}

fn render_title(app: &App, area: Rect, buf: &mut Buffer) {
    let narrow = area.width < 100;
    let link = app.link.as_ref().map_or("connecting", |l| l.name.as_str());
    let link = if narrow { link.trim_start_matches("built-in ") } else { link };
    let mut spans = vec![
        Span::styled(" pitwall ", theme::TITLE),
        Span::styled(format!("│ {link} │ "), theme::LABEL),
        Span::styled(format!(" {} ", mode_label(app)), theme::mode(app.control.mode)),
        Span::raw(" "),
    ];
    if let Some(progress) = app.evaluation_progress() {
        spans.push(Span::styled(format!(" EVAL {} ", progress.describe()), theme::WARN));
        spans.push(Span::raw(" "));
    }
    match &app.recording {
        Recording::On { written, .. } if narrow => {
            spans.push(Span::styled(format!(" ● REC {written} "), theme::REC));
        }
        Recording::On { written, bytes, .. } => spans.push(Span::styled(
            format!(" ● REC {written} frames {:.1} MB ", *bytes as f64 / 1e6),
            theme::REC,
        )),
        Recording::Starting => spans.push(Span::styled(" ● starting recording ", theme::WARN)),
        Recording::Off => spans.push(Span::styled("○ not recording", theme::LABEL)),
    }
    if app.paused {
        spans.push(Span::styled("  PAUSED", theme::WARN));
    }
    Paragraph::new(Line::from(spans)).render(area, buf);
}

fn render_camera(app: &App, camera: &mut CameraPane, area: Rect, buf: &mut Buffer) {
    let block = Block::bordered()
        .border_style(theme::BORDER)
        .title(Span::styled(" center camera ", theme::TITLE));
    let inner = block.inner(area);
    block.render(area, buf);
    if let (Some(view), true) = (&app.camera, app.connected) {
        camera.render(view, inner, buf);
    } else {
        {
            let text = vec![
                Line::raw(""),
                Line::styled("no signal", theme::WARN),
                Line::styled(app.link_status.clone(), theme::LABEL),
            ];
            Paragraph::new(text).centered().render(inner, buf);
        }
    }
}

fn render_side(app: &App, area: Rect, buf: &mut Buffer) {
    let mode_rows = if area.height >= 20 { 3 } else { 1 };
    let [mode, drive, laps, model] = Layout::vertical([
        Constraint::Length(mode_rows),
        Constraint::Length(6),
        Constraint::Length(6),
        Constraint::Min(0),
    ])
    .areas(area);
    let style = theme::mode(app.control.mode);
    let big = if mode_rows == 3 {
        vec![Line::raw(""), Line::styled(mode_label(app), style), Line::raw("")]
    } else {
        vec![Line::styled(mode_label(app), style)]
    };
    Paragraph::new(big).style(style).centered().render(mode, buf);
    render_drive(app, drive, buf);
    render_laps(app, laps, buf);
    render_model(app, model, buf);
}

fn render_drive(app: &App, area: Rect, buf: &mut Buffer) {
    let block = theme::panel("drive");
    let inner = block.inner(area);
    block.render(area, buf);
    let frame = app.last_frame.as_ref();
    let speed = frame.map_or(0.0, |f| f.frame.speed_mph);
    let executed = frame.map(|f| f.executed).unwrap_or_default();
    let expert = (app.control.mode != Mode::Autonomous).then_some(app.control.expert);
    let rows = Layout::vertical([Constraint::Length(1); 4]).split(inner);
    // While the expert's speed is held, that speed replaces the model's set speed (which only
    // matters while the model drives), so the line fits the narrow panel.
    let mut speeds = vec![
        Span::styled(format!("{speed:5.1}"), theme::VALUE),
        Span::styled(format!(" mph cap {:.0} ", app.speed_cap_mph), theme::LABEL),
    ];
    match app.control.hold_mph {
        Some(hold) => speeds.push(Span::styled(format!("hold {hold:.0}"), theme::WARN)),
        None => speeds.push(Span::styled(format!("set {:.0}", app.set_speed_mph), theme::LABEL)),
    }
    Paragraph::new(Line::from(speeds)).render(rows[0], buf);
    let gauges = [
        ("steer", -1.0, executed.steering, expert.map(|e| e.steering)),
        ("thr  ", 0.0, executed.throttle, expert.map(|e| e.throttle)),
        ("brake", 0.0, executed.brake, expert.map(|e| e.brake)),
    ];
    for (row, (label, lo, value, hand)) in rows[1..].iter().zip(gauges) {
        let [l, g, v] =
            Layout::horizontal([Constraint::Length(6), Constraint::Min(3), Constraint::Length(6)])
                .areas(*row);
        Span::styled(label, theme::LABEL).render(l, buf);
        DualGauge { lo, hi: 1.0, executed: value, expert: hand }.render(g, buf);
        Span::styled(format!("{value:+5.2}"), theme::VALUE).render(v, buf);
    }
}

fn fmt_s(v: Option<f64>) -> String {
    v.map_or_else(|| "  -  ".into(), |s| format!("{s:5.1}"))
}

fn render_laps(app: &App, area: Rect, buf: &mut Buffer) {
    let block = theme::panel("laps");
    let inner = block.inner(area);
    block.render(area, buf);
    let l = &app.laps;
    if !l.timed && app.last_frame.is_some() {
        Paragraph::new(vec![
            Line::styled("no lap timing:", theme::WARN),
            Line::styled("this simulator sends no truth", theme::LABEL),
        ])
        .render(inner, buf);
        return;
    }
    let kv = |k: &str, v: String| {
        [Span::styled(format!("{k} "), theme::LABEL), Span::styled(v, theme::VALUE)]
    };
    let first = match app.evaluation_progress() {
        Some(p @ EvalProgress::Lap(_)) => Line::from(
            [
                vec![Span::styled(format!("eval {} ", p.describe()), theme::WARN)],
                kv("now", fmt_s(l.lap_time_s)).to_vec(),
            ]
            .concat(),
        ),
        Some(p) => Line::styled(format!("eval: {}", p.describe()), theme::WARN),
        None => Line::from(
            [kv("lap", format!("{:<3}", l.completed.len() + 1)), kv(" now", fmt_s(l.lap_time_s))]
                .concat(),
        ),
    };
    let lines = vec![
        first,
        Line::from([kv("last", fmt_s(l.last())), kv(" best", fmt_s(l.best()))].concat()),
        Line::from(
            [
                kv("avg5", fmt_s(l.average_last_five())),
                kv(" clean", format!("{}/{}", l.clean(), l.completed.len())),
            ]
            .concat(),
        ),
        Line::from(
            [
                kv("edge", format!("{:<3}", l.excursions())),
                kv(" collisions", l.collisions().to_string()),
            ]
            .concat(),
        ),
    ];
    Paragraph::new(lines).render(inner, buf);
}

fn render_model(app: &App, area: Rect, buf: &mut Buffer) {
    let width = usize::from(area.width.saturating_sub(1));
    let model = app.model.as_ref().map_or_else(
        || "model: none loaded".into(),
        |m| format!("model: {} ({})", m.name, m.heads),
    );
    let prediction = app
        .model
        .as_ref()
        .and_then(|m| m.decision)
        .map_or_else(String::new, |d| format!("predicts {:+.2} · ", d.prediction.steering));
    let driving = match app.last_frame.as_ref().map(|f| f.by) {
        Some(DrivenBy::Pilot) => "the model drives",
        Some(DrivenBy::Expert) => "the expert drives",
        None => "",
    };
    let mut lines: Vec<Line> = wrap(&model, width)
        .into_iter()
        .map(|l| Line::styled(format!(" {l}"), theme::VALUE))
        .collect();
    for text in
        [format!("{prediction}{driving}"), format!("interventions {}", app.control.interventions)]
    {
        lines.extend(
            wrap(&text, width).into_iter().map(|l| Line::styled(format!(" {l}"), theme::LABEL)),
        );
    }
    Paragraph::new(lines).render(area, buf);
}

fn render_log(app: &App, area: Rect, buf: &mut Buffer) {
    let clock = if app.clock_is_sim_time() { "sim s" } else { "wall s" };
    let scrolled = if app.log.scroll > 0 {
        format!(" · {} newer below: {} ", app.log.scroll, key_of(app, Action::LogNewer))
    } else {
        String::new()
    };
    let block = Block::bordered()
        .border_style(theme::BORDER)
        .title(Span::styled(format!(" events ({clock}){scrolled} "), theme::TITLE));
    let mut inner = block.inner(area);
    block.render(area, buf);
    if let Some(verdict) = &app.log.verdict {
        let style = if verdict.pass { theme::PASS } else { theme::FAIL };
        let text = format!("{} · {} dismisses", verdict.text, key_of(app, Action::Dismiss));
        let pinned = wrap(&text, usize::from(inner.width));
        let rows = (pinned.len() as u16).min(inner.height.saturating_sub(1));
        let lines: Vec<Line> = pinned.into_iter().map(|l| Line::styled(l, style)).collect();
        Paragraph::new(lines).render(Rect { height: rows, ..inner }, buf);
        inner.y += rows;
        inner.height -= rows;
    }
    // Wrapped lines of the newest messages, bottom up, from the scroll position.
    let width = usize::from(inner.width.saturating_sub(8)).max(10);
    let mut lines: Vec<Line> = Vec::new();
    let shown = app.log.len().saturating_sub(app.log.scroll);
    for (t, message) in app.log.iter().take(shown).rev() {
        let wrapped = wrap(message, width);
        for (i, text) in wrapped.into_iter().enumerate().rev() {
            let stamp = if i == 0 { format!("{t:7.1} ") } else { " ".repeat(8) };
            lines.push(Line::from(vec![Span::styled(stamp, theme::LABEL), Span::raw(text)]));
        }
        if lines.len() >= usize::from(inner.height) {
            break;
        }
    }
    let skip = lines.len().saturating_sub(usize::from(inner.height));
    lines.reverse();
    Paragraph::new(lines.into_iter().skip(skip).collect::<Vec<_>>()).render(inner, buf);
}

/// The first key bound to `action` on the drive screen, for hints.
fn key_of(app: &App, action: Action) -> String {
    app.keymap.bindings_of(action).0.into_iter().next().unwrap_or_else(|| action.name().into())
}

fn ms(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |s| format!("{:.1}ms", s * 1e3))
}

fn render_status(app: &App, area: Rect, buf: &mut Buffer) {
    let t = &app.timing;
    let link = if app.connected {
        t.fps().map_or_else(|| "link up".into(), |f| format!("{f:.1} fps"))
    } else {
        "no link".into()
    };
    let keys = match app.control.keyboard.reporting() {
        KeyReporting::PressRelease => "keys: release events",
        KeyReporting::RepeatFallback => "keys: repeat",
    };
    let pad = match (app.pads.first(), &app.pad_error) {
        (Some((_, name)), _) => format!("pad: {name}"),
        (None, Some(_)) => "pad: unavailable".into(),
        (None, None) => "pad: none".into(),
    };
    // In screen order, each with its rank: where the width is short the lowest ranks go first,
    // so a narrow terminal keeps the frame rate, the keyboard mode and the way to help.
    let mut parts: Vec<(u8, String)> =
        vec![(0, link), (3, format!("key→sim {}", ms(t.input_latency_s)))];
    if app.model.is_some() {
        parts.push((4, format!("model {}", ms(t.model_latency_s))));
    }
    parts.extend([(5, format!("draw {}", ms(t.redraw_s))), (1, keys.to_owned()), (6, pad)]);
    parts.push((2, "? help".to_owned()));
    let joined = |parts: &[(u8, String)]| {
        let texts: Vec<&str> = parts.iter().map(|(_, p)| p.as_str()).collect();
        format!(" {}", texts.join(" │ "))
    };
    while parts.len() > 1 && joined(&parts).chars().count() > usize::from(area.width) {
        let lowest = parts.iter().enumerate().max_by_key(|(_, (rank, _))| *rank).map(|(i, _)| i);
        parts.remove(lowest.unwrap_or(0));
    }
    let text = joined(&parts);
    Paragraph::new(Span::styled(text, theme::LABEL)).render(area, buf);
}
