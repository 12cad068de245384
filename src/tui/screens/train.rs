//! The train screen.
//!
//! ```text
//! ┌ title: pitwall · train · phase ──────────────────────────────────────────────┐
//! │ ┌ sessions ───────────────────────────────────┐ ┌ run ─────────────────────┐ │
//! │ │ [x] 2026-12-13T16-20-00Z   1,234 frames r2  │ │ stage, epochs, start from│ │
//! │ └─────────────────────────────────────────────┘ └──────────────────────────┘ │
//! │ ┌ loss: steering ───────────┐┌ loss: throttle ┐ ┌ last evaluation ─────────┐ │
//! │ │ batch · train · val · mean ││               │ │ model, verdict, laps     │ │
//! │ └───────────────────────────┘└───────────────┘ └──────────────────────────┘ │
//! │ progress: epoch, batch, samples/s, time left, best                           │
//! └ keys ────────────────────────────────────────────────────────────────────────┘
//! ```
//!
//! Losses are drawn on a log scale: they fall by orders of magnitude, and a linear axis would
//! flatten everything after the first epoch. The training loss is measured on augmented images
//! with dropout on, so it can sit above the validation loss and even above the line of always
//! predicting the mean label; the legend says so, since it otherwise reads as a model worse
//! than the mean.

use std::fmt::Write as _;

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Chart, Dataset, Gauge, GraphType, Paragraph, Widget};

use crate::input::Action;
use crate::tui::app::App;
use crate::tui::theme;
use crate::tui::training::state::{Curves, Phase, TrainRun};
use crate::tui::widgets::text::{abbreviate, wrap};

/// Draws the whole train screen.
pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let narrow = area.width < 100;
    let [title, top, middle, progress, keys] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Length(if narrow { 9 } else { 8 }),
        Constraint::Min(8),
        Constraint::Length(4),
        Constraint::Length(if narrow { 2 } else { 1 }),
    ])
    .areas(area);
    render_title(app, title, buf);
    let side = if area.width >= 100 { 40 } else { 32 };
    let [sessions, settings] =
        Layout::horizontal([Constraint::Min(20), Constraint::Length(side)]).areas(top);
    render_sessions(app, sessions, buf);
    render_settings(app, settings, buf);
    let [losses, eval] =
        Layout::horizontal([Constraint::Min(20), Constraint::Length(side)]).areas(middle);
    render_losses(app, losses, buf);
    super::train_eval::render(app, eval, buf);
    render_progress(app, progress, buf);
    render_keys(app, keys, buf);
}

fn phase_text(run: Option<&TrainRun>) -> (String, Style) {
    match run.map(|r| &r.phase) {
        None => ("not started".into(), theme::LABEL),
        Some(Phase::Loading) => ("decoding the sessions".into(), theme::WARN),
        Some(Phase::Training) => ("training".into(), theme::VALUE),
        Some(Phase::Cancelling) => ("cancelling".into(), theme::WARN),
        Some(Phase::Finished { cancelled: false, .. }) => ("finished".into(), theme::VALUE),
        Some(Phase::Finished { cancelled: true, .. }) => {
            ("cancelled (best weights kept)".into(), theme::WARN)
        }
        Some(Phase::Failed(_)) => ("failed".into(), theme::WARN),
    }
}

fn render_title(app: &App, area: Rect, buf: &mut Buffer) {
    let (phase, style) = phase_text(app.train.run.as_ref());
    Paragraph::new(Line::from(vec![
        Span::styled(" pitwall ", theme::TITLE),
        Span::styled("│ train │ ", theme::LABEL),
        Span::styled(phase, style),
        Span::styled(
            if area.width < 100 {
                "   (the sim is paused here)"
            } else {
                "   (the simulator is paused while this screen is open)"
            },
            theme::LABEL,
        ),
    ]))
    .render(area, buf);
}

fn render_sessions(app: &App, area: Rect, buf: &mut Buffer) {
    let screen = &app.train;
    let block = theme::panel("sessions");
    let inner = block.inner(area);
    block.render(area, buf);
    if screen.reading || screen.sessions.is_empty() {
        let line = if screen.reading {
            Line::styled("reading the workspace...", theme::LABEL)
        } else {
            Line::styled("no sessions in the workspace: record one with r", theme::WARN)
        };
        Paragraph::new(line).render(inner, buf);
        return;
    }
    let rows = usize::from(inner.height);
    let first = screen.cursor.saturating_sub(rows.saturating_sub(1));
    let lines: Vec<Line> = screen
        .sessions
        .iter()
        .zip(&screen.chosen)
        .enumerate()
        .skip(first)
        .take(rows)
        .map(|(i, (s, chosen))| {
            let mark = if *chosen { "[x]" } else { "[ ]" };
            let style = if i == screen.cursor { theme::SELECTED } else { theme::VALUE };
            Line::from(vec![
                Span::styled(format!("{mark} {}", s.name), style),
                Span::styled(format!("  {} frames  rev {}", s.frames, s.revision), theme::LABEL),
            ])
        })
        .collect();
    Paragraph::new(lines).render(inner, buf);
}

fn render_settings(app: &App, area: Rect, buf: &mut Buffer) {
    let screen = &app.train;
    let block = theme::panel("run");
    let inner = block.inner(area);
    block.render(area, buf);
    let chosen = screen.chosen.iter().filter(|c| **c).count();
    let frames: usize = screen
        .sessions
        .iter()
        .zip(&screen.chosen)
        .filter(|(_, c)| **c)
        .map(|(s, _)| s.frames)
        .sum();
    let start = match (&app.model, screen.stage) {
        (Some(m), crate::train::Stage::Throttle) => m.name.clone(),
        (None, crate::train::Stage::Throttle) => "load a model first".into(),
        _ => "fresh weights".into(),
    };
    let label_width = if inner.width < 36 { 7 } else { 11 };
    let value_width = usize::from(inner.width.saturating_sub(label_width as u16));
    let row = |label: &str, value: String| -> Vec<Line<'static>> {
        wrap(&value, value_width)
            .into_iter()
            .enumerate()
            .map(|(i, v)| {
                let label = if i == 0 { label } else { "" };
                Line::from(vec![
                    Span::styled(format!("{label:<label_width$}"), theme::LABEL),
                    Span::styled(v, theme::VALUE),
                ])
            })
            .collect()
    };
    let mut lines = [
        row("stage", screen.stage.to_string()),
        row("epochs", format!("{} per stage", screen.epochs)),
        row("data", format!("{chosen} session(s), {frames} frames")),
        row(if label_width < 11 { "from" } else { "start from" }, start),
        row("recipe", recipe()),
    ]
    .concat();
    if let Some(Phase::Finished { path, .. }) = app.train.run.as_ref().map(|r| &r.phase) {
        let name = path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        lines.extend(row("model", name));
    }
    Paragraph::new(lines).render(inner, buf);
}

/// The trainer's defaults, which the screen's runs use.
fn recipe() -> String {
    let c = crate::train::TrainConfig::default();
    format!("batch {}, Adam {:.0e}", c.batch, c.lr)
}

fn render_losses(app: &App, area: Rect, buf: &mut Buffer) {
    let curves = app.train.run.as_ref().map_or(&[][..], |r| r.curves.as_slice());
    if curves.is_empty() {
        let block = theme::panel("loss");
        let inner = block.inner(area);
        block.render(area, buf);
        let text = match app.train.run.as_ref().map(|r| &r.phase) {
            Some(Phase::Failed(message)) => Line::styled(message.clone(), theme::WARN),
            Some(_) => Line::styled("waiting for the first batch", theme::LABEL),
            None => {
                Line::styled("choose sessions and start: the loss curves appear here", theme::LABEL)
            }
        };
        Paragraph::new(text).render(inner, buf);
        return;
    }
    let epochs = app.train.run.as_ref().map_or(1, |r| r.request.epochs);
    let areas = Layout::horizontal(vec![Constraint::Fill(1); curves.len()]).split(area);
    for (c, a) in curves.iter().zip(areas.iter()) {
        loss_chart(c, epochs, *a, buf);
    }
}

fn log10(v: f64) -> f64 {
    v.max(1e-12).log10()
}

fn loss_chart(curves: &Curves, epochs: u32, area: Rect, buf: &mut Buffer) {
    let log =
        |points: &[(f64, f64)]| points.iter().map(|&(x, y)| (x, log10(y))).collect::<Vec<_>>();
    let (batches, train, val) = (log(&curves.batches), log(&curves.train), log(&curves.val));
    let x_max = f64::from(epochs.max(1));
    let baseline: Vec<(f64, f64)> =
        curves.baseline.map(|b| vec![(0.0, log10(b)), (x_max, log10(b))]).unwrap_or_default();
    let ys = batches.iter().chain(&train).chain(&val).chain(&baseline).map(|p| p.1);
    let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), y| (l.min(y), h.max(y)));
    let (lo, hi) =
        if lo.is_finite() { (lo.floor(), hi.ceil().max(lo.floor() + 1.0)) } else { (-3.0, 0.0) };
    let datasets = vec![
        Dataset::default()
            .name("batch")
            .marker(Marker::Braille)
            .graph_type(GraphType::Scatter)
            .style(Style::new().fg(Color::DarkGray))
            .data(&batches),
        Dataset::default()
            .name("mean label (val)")
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::new().fg(Color::Red))
            .data(&baseline),
        Dataset::default()
            .name("train (aug+dropout)")
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::new().fg(Color::Cyan))
            .data(&train),
        Dataset::default()
            .name("validation")
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::new().fg(Color::Yellow))
            .data(&val),
    ];
    let best = curves.best.map_or_else(String::new, |(e, l)| format!(" · best {l:.2e} @ {e}"));
    let title = format!("loss: {}{best}", curves.head.name());
    let y_labels: Vec<Span> = [lo, f64::midpoint(lo, hi), hi]
        .iter()
        .map(|&y| Span::raw(format!("{:.0e}", 10f64.powf(y))))
        .collect();
    Chart::new(datasets)
        .block(theme::panel(&title))
        .hidden_legend_constraints((Constraint::Ratio(1, 2), Constraint::Ratio(1, 2)))
        .x_axis(
            Axis::default()
                .bounds([0.0, x_max])
                .labels(vec![Span::raw("0"), Span::raw(format!("{epochs} epochs"))])
                .style(theme::LABEL),
        )
        .y_axis(Axis::default().bounds([lo, hi]).labels(y_labels).style(theme::LABEL))
        .render(area, buf);
}

fn render_progress(app: &App, area: Rect, buf: &mut Buffer) {
    let block = theme::panel("progress");
    let inner = block.inner(area);
    block.render(area, buf);
    let [gauge, message] =
        Layout::vertical([Constraint::Length(1), Constraint::Length(1)]).areas(inner);
    // The latest word from the screen's actions ("choose at least one session"), which the
    // drive screen's event log would otherwise keep out of sight.
    if let Some((_, said)) = app.log.back() {
        Line::styled(abbreviate(said, usize::from(message.width)), theme::WARN)
            .render(message, buf);
    }
    let Some(run) = &app.train.run else { return };
    let mut label = match run.at {
        Some((head, epoch, batch, batches)) => {
            format!("{} epoch {epoch}/{} batch {batch}/{batches}", head.name(), run.request.epochs)
        }
        None => phase_text(Some(run)).0,
    };
    if let Some(s) = run.samples_per_s {
        let _ = write!(label, " · {s:.0} samples/s");
    }
    if let Some(eta) = run.eta_s(app.now) {
        let _ = write!(label, " · {:.0} s left", eta.ceil());
    }
    Gauge::default()
        .gauge_style(Style::new().fg(Color::Cyan).bg(Color::Black))
        .ratio(run.fraction_done())
        .label(label)
        .render(gauge, buf);
}

fn render_keys(app: &App, area: Rect, buf: &mut Buffer) {
    // The last binding: the keymap orders named keys (esc) after letters (t).
    let key = |a: Action| app.keymap.train_bindings_of(a).last().cloned().unwrap_or_default();
    let more =
        app.keymap.train_bindings_of(Action::MoreEpochs).first().cloned().unwrap_or_default();
    let epochs = format!("{more}/{}", key(Action::FewerEpochs));
    let mut spans = vec![
        Span::styled(format!(" {} ", key(Action::ToggleSession)), theme::VALUE),
        Span::styled("choose ", theme::LABEL),
        Span::styled(format!(" {} ", key(Action::CycleStage)), theme::VALUE),
        Span::styled("stage ", theme::LABEL),
        Span::styled(format!(" {epochs} "), theme::VALUE),
        Span::styled("epochs ", theme::LABEL),
    ];
    let pairs = [
        (Action::StartTraining, "start"),
        (Action::CancelTraining, "cancel"),
        (Action::LoadTrained, "load"),
        (Action::EvaluateTrained, "evaluate"),
        (Action::Back, "drive"),
    ];
    for (action, what) in pairs {
        spans.push(Span::styled(format!(" {} ", key(action)), theme::VALUE));
        spans.push(Span::styled(format!("{what} "), theme::LABEL));
    }
    Paragraph::new(Line::from(spans)).wrap(ratatui::widgets::Wrap { trim: true }).render(area, buf);
}
