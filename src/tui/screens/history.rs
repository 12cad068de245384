//! The laps/history screen: the workspace's iterations table (iteration, laps of data, frames,
//! model, max stable speed, ALT, edge check, pass) over two plots against training frames: max
//! stable speed and ALT, one point per model that passed, the plots of the method's tables.
//!
//! ```text
//! ┌ history: N models · esc back ─────────────────────────────────────────────┐
//! │ iter  laps  frames  max mph   ALT s   edge  pass  runs  model              │
//! └───────────────────────────────────────────────────────────────────────────┘
//! ┌ max stable speed vs frames ───────┐┌ ALT vs frames ───────────────────────┐
//! └───────────────────────────────────┘└──────────────────────────────────────┘
//! ```

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Chart, Dataset, GraphType, Paragraph, Row, Table, Widget};

use crate::eval::history::Iteration;
use crate::tui::app::App;
use crate::tui::theme;

/// Draws the screen.
pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let crate::tui::screen::Screen::History(view) = &app.screen else { return };
    let Some(rows) = &view.rows else {
        Paragraph::new("reading the history...").block(theme::panel("history")).render(area, buf);
        return;
    };
    let table_height = (rows.len() as u16 + 3).clamp(5, area.height / 2);
    let [table, plots, status] = Layout::vertical([
        Constraint::Length(table_height),
        Constraint::Min(6),
        Constraint::Length(1),
    ])
    .areas(area);
    render_table(rows, table, buf);
    let [speed, alt] =
        Layout::horizontal([Constraint::Ratio(1, 2), Constraint::Ratio(1, 2)]).areas(plots);
    let passed: Vec<&Iteration> = rows.iter().filter(|r| r.pass).collect();
    let points = |f: fn(&Iteration) -> Option<f64>| -> Vec<(f64, f64)> {
        passed.iter().filter_map(|r| Some((r.frames as f64, f(r)?))).collect()
    };
    plot("max stable speed, mph", &points(|r| r.max_stable_speed_mph), speed, buf);
    plot("ALT at that speed, s", &points(|r| r.alt_s), alt, buf);
    let mut spans = vec![Span::styled(" esc/H back", theme::LABEL)];
    if let Some(first) = view.warnings.first() {
        spans.push(Span::styled(
            format!(" · {} unreadable lines (first: {first})", view.warnings.len()),
            theme::WARN,
        ));
    }
    Line::from(spans).render(status, buf);
}

fn cell(v: Option<String>) -> String {
    v.unwrap_or_else(|| "-".into())
}

fn render_table(rows: &[Iteration], area: Rect, buf: &mut Buffer) {
    let title = format!("history: {} models", rows.len());
    if rows.is_empty() {
        Paragraph::new("no models yet: train one (t) and evaluate it (e), or pitwall train / eval")
            .block(theme::panel(&title))
            .render(area, buf);
        return;
    }
    let header =
        Row::new(["iter", "laps", "frames", "max mph", "ALT s", "edge", "pass", "runs", "model"])
            .style(theme::LABEL);
    // The newest models are the ones the expert is looking at: show the last rows that fit.
    let fit = usize::from(area.height.saturating_sub(3));
    let shown = &rows[rows.len().saturating_sub(fit)..];
    let body = shown.iter().map(|r| {
        let pass = match (r.evaluations, r.pass) {
            (0, _) => Span::styled("-", theme::LABEL),
            (_, true) => Span::styled("yes", theme::GOOD),
            (_, false) => Span::styled("no", theme::WARN),
        };
        Row::new(vec![
            Line::from(r.iteration.to_string()),
            Line::from(cell(r.laps.map(|l| l.to_string()))),
            Line::from(r.frames.to_string()),
            Line::from(cell(r.max_stable_speed_mph.map(|s| format!("{s:.0}")))),
            Line::from(cell(r.alt_s.map(|a| format!("{a:.2}")))),
            Line::from(cell(r.edge_check.map(|e| if e { "clean" } else { "over" }.to_owned()))),
            Line::from(pass),
            Line::from(r.evaluations.to_string()),
            Line::from(model_name(&r.model)),
        ])
    });
    Table::new(
        body,
        [
            Constraint::Length(4),
            Constraint::Length(5),
            Constraint::Length(7),
            Constraint::Length(7),
            Constraint::Length(7),
            Constraint::Length(5),
            Constraint::Length(4),
            Constraint::Length(4),
            Constraint::Min(10),
        ],
    )
    .header(header)
    .block(theme::panel(&title))
    .render(area, buf);
}

/// The model's file name: the folders are the same for every row.
fn model_name(path: &str) -> String {
    std::path::Path::new(path)
        .file_name()
        .map_or_else(|| path.to_owned(), |n| n.to_string_lossy().into_owned())
}

fn plot(title: &str, points: &[(f64, f64)], area: Rect, buf: &mut Buffer) {
    let title = if area.width < 50 {
        format!("{title} vs frames")
    } else {
        format!("{title} vs training frames")
    };
    if points.is_empty() {
        Paragraph::new("no model has passed the protocol yet")
            .style(theme::LABEL)
            .block(theme::panel(&title))
            .render(area, buf);
        return;
    }
    let (x0, x1) = bounds(points.iter().map(|p| p.0));
    // One model, or models on the same data: an axis around the point.
    let (x0, x1) = if x1 - x0 < 1.0 { ((x0 - 100.0).max(0.0), x1 + 100.0) } else { (x0, x1) };
    let (y0, y1) = bounds(points.iter().map(|p| p.1));
    // Ten percent of room above and below, so the points sit inside the frame.
    let (y0, y1) = ((y0 * 0.9).floor(), (y1 * 1.1).ceil().max(1.0));
    let datasets = vec![
        Dataset::default()
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::new().fg(Color::Cyan))
            .data(points),
        Dataset::default()
            .marker(Marker::Dot)
            .graph_type(GraphType::Scatter)
            .style(Style::new().fg(Color::Yellow))
            .data(points),
    ];
    Chart::new(datasets)
        .block(theme::panel(&title))
        .x_axis(
            Axis::default()
                .bounds([x0, x1])
                .labels(vec![Span::raw(format!("{x0:.0}")), Span::raw(format!("{x1:.0}"))])
                .style(theme::LABEL),
        )
        .y_axis(
            Axis::default()
                .bounds([y0, y1])
                .labels(vec![Span::raw(format!("{y0:.0}")), Span::raw(format!("{y1:.0}"))])
                .style(theme::LABEL),
        )
        .render(area, buf);
}

/// The range of `values` (one point: the point itself; none: 0..1).
fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
    if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) }
}
