//! The review timelines: a detail strip (one frame per column around the cursor: steering,
//! throttle and the model's prediction as lines, then marks) and an overview of the whole
//! session (marks per column, the cursor and the selection).

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style};
use ratatui::symbols::Marker;
use ratatui::widgets::{Axis, Chart, Dataset, GraphType, Widget};

use super::app::ReviewApp;
use crate::tui::theme;

fn mark(app: &ReviewApp, i: usize) -> (char, Style) {
    let c = app.frame_marks.get(i).copied().unwrap_or('·');
    let style = match c {
        'C' | 'x' => Style::new().fg(Color::Red),
        'E' | '~' => Style::new().fg(Color::Yellow),
        'I' => Style::new().fg(Color::Magenta),
        'B' => Style::new().fg(Color::Cyan),
        '|' => Style::new().fg(Color::White),
        _ => theme::BORDER,
    };
    (c, style)
}

/// Frames shown by the detail strip for an inner width.
fn window(app: &ReviewApp, width: usize) -> (usize, usize) {
    let n = app.len();
    let start = app.cursor.saturating_sub(width / 2).min(n.saturating_sub(width));
    (start, (start + width).min(n))
}

/// One frame per column around the cursor.
pub fn detail(app: &ReviewApp, area: Rect, buf: &mut Buffer) {
    if area.height < 3 || area.width < 10 || app.is_empty() {
        return;
    }
    let [chart_area, marks_area, select_area] =
        Layout::vertical([Constraint::Min(1), Constraint::Length(1), Constraint::Length(1)])
            .areas(area);
    let (a, b) = window(app, usize::from(area.width));
    let x = |i: usize| i as f64;
    let steering: Vec<(f64, f64)> = (a..b).map(|i| (x(i), app.view.frames[i].steering)).collect();
    let throttle: Vec<(f64, f64)> = (a..b).map(|i| (x(i), app.view.frames[i].throttle)).collect();
    let model: Vec<(f64, f64)> =
        (a..b).filter_map(|i| app.predictions[i].map(|p| (x(i), p))).collect();
    let cursor = [(x(app.cursor), -1.0), (x(app.cursor), 1.0)];
    let mut datasets = vec![
        Dataset::default()
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::new().fg(Color::Green))
            .data(&throttle),
        Dataset::default()
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::new().fg(Color::Yellow))
            .data(&steering),
        Dataset::default()
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::new().fg(Color::White))
            .data(&cursor),
    ];
    if !model.is_empty() {
        datasets.push(
            Dataset::default()
                .marker(Marker::Braille)
                .graph_type(GraphType::Line)
                .style(Style::new().fg(Color::Magenta))
                .data(&model),
        );
    }
    Chart::new(datasets)
        .x_axis(Axis::default().bounds([x(a), x(b.max(a + 1) - 1).max(x(a) + 1.0)]))
        .y_axis(Axis::default().bounds([-1.0, 1.0]))
        .render(chart_area, buf);
    let selection = app.selection();
    for (col, i) in (a..b).enumerate() {
        let (c, style) = mark(app, i);
        let px = marks_area.x + col as u16;
        buf[(px, marks_area.y)].set_char(c).set_style(style);
        let s = if i == app.cursor {
            '▲'
        } else if selection.is_some_and(|r| r.iter().contains(&i)) {
            '━'
        } else {
            ' '
        };
        buf[(px, select_area.y)].set_char(s).set_style(Style::new().fg(Color::Cyan));
    }
}

/// The whole session, one bucket of frames per column.
pub fn overview(app: &ReviewApp, area: Rect, buf: &mut Buffer) {
    if area.height < 2 || area.width < 4 || app.is_empty() {
        return;
    }
    let n = app.len();
    let w = usize::from(area.width);
    let bucket = |col: usize| (col * n / w, ((col + 1) * n / w).max(col * n / w + 1).min(n));
    let selection = app.selection();
    for col in 0..w {
        let (from, to) = bucket(col);
        // The most important mark in the bucket wins.
        let best = (from..to)
            .map(|i| mark(app, i))
            .min_by_key(|(c, _)| "CEIB|x~·".find(*c).unwrap_or(usize::MAX));
        if let Some((c, style)) = best {
            buf[(area.x + col as u16, area.y)].set_char(c).set_style(style);
        }
        let here = (from..to).contains(&app.cursor);
        let selected = selection.is_some_and(|r| r.start < to && from < r.end);
        let s = if here {
            '▲'
        } else if selected {
            '━'
        } else {
            ' '
        };
        buf[(area.x + col as u16, area.y + 1)].set_char(s).set_style(Style::new().fg(Color::Cyan));
    }
}
