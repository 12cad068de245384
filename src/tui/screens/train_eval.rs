//! The train screen's evaluation panel: the lap panel of the loaded model's last evaluation,
//! and, once the new model has run the same protocol, the two side by side row by row.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget};

use crate::eval::EvalReport;
use crate::tui::app::App;
use crate::tui::theme;
use crate::tui::training::state::Comparison;

fn model_name(report: &EvalReport) -> String {
    std::path::Path::new(&report.model)
        .file_name()
        .map_or_else(|| report.model.clone(), |n| n.to_string_lossy().into_owned())
}

fn verdict(report: &EvalReport) -> Span<'static> {
    if report.verdict.pass {
        Span::styled("PASS", theme::VALUE)
    } else {
        Span::styled("FAIL", theme::WARN)
    }
}

fn alt(report: &EvalReport) -> String {
    report.alt_s.map_or_else(|| "-".into(), |a| format!("{a:.2} s"))
}

/// The panel beside the loss: the previous model's last evaluation, or both side by side.
pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let title = if app.train.comparison.is_some() { "before · after" } else { "last evaluation" };
    let block = theme::panel(title);
    let inner = block.inner(area);
    block.render(area, buf);
    if let Some(comparison) = &app.train.comparison {
        render_comparison(app.train.previous_eval.as_ref(), comparison, inner, buf);
        return;
    }
    let Some(report) = &app.train.previous_eval else {
        let text = if app.model.is_some() {
            "the loaded model has no evaluation yet: e on the drive screen runs one"
        } else {
            "no model loaded: nothing to compare with"
        };
        Paragraph::new(Line::styled(text, theme::LABEL))
            .wrap(ratatui::widgets::Wrap { trim: true })
            .render(inner, buf);
        return;
    };
    let speed =
        report.set_speed_mph.map_or_else(|| "own throttle".into(), |s| format!("{s:.0} mph"));
    let mut lines = vec![
        Line::from(Span::styled(model_name(report), theme::VALUE)),
        Line::from(vec![
            verdict(report),
            Span::styled(format!(" {} · {speed}", report.track), theme::LABEL),
        ]),
        Line::from(vec![
            Span::styled("ALT ", theme::LABEL),
            Span::styled(alt(report), theme::VALUE),
            Span::styled(format!("  edges {}", report.edge_excursions), theme::LABEL),
        ]),
    ];
    let room = usize::from(inner.height).saturating_sub(lines.len());
    for (i, lap) in report.laps.iter().enumerate().take(room) {
        lines.push(Line::from(vec![
            Span::styled(format!("lap {} ", i + 1), theme::LABEL),
            Span::styled(format!("{:6.2} s", lap.time_s), theme::VALUE),
            Span::styled(
                format!(" edge {} crash {}", lap.edge_excursions, lap.collisions),
                theme::LABEL,
            ),
        ]));
    }
    Paragraph::new(lines).render(inner, buf);
}

/// The previous model's evaluation and the new one's, row by row.
fn render_comparison(
    before: Option<&EvalReport>,
    after: &Comparison,
    area: Rect,
    buf: &mut Buffer,
) {
    let after = match after {
        Comparison::Running => None,
        Comparison::Done(report) => Some(report.as_ref()),
        Comparison::Failed(message) => {
            Paragraph::new(Line::styled(message.clone(), theme::WARN))
                .wrap(ratatui::widgets::Wrap { trim: true })
                .render(area, buf);
            return;
        }
    };
    let cell = |r: Option<&EvalReport>, f: &dyn Fn(&EvalReport) -> Span<'static>| {
        r.map_or_else(|| Span::styled("-", theme::LABEL), f)
    };
    let width = usize::from(area.width.saturating_sub(8) / 2).max(6);
    let row = |label: &str, a: Span<'static>, b: Span<'static>| {
        let pad = |s: Span<'static>| {
            let text: String = s.content.chars().take(width - 1).collect();
            Span::styled(format!("{text:<width$}"), s.style)
        };
        Line::from(vec![Span::styled(format!("{label:<8}"), theme::LABEL), pad(a), pad(b)])
    };
    let value = |s: String| Span::styled(s, theme::VALUE);
    let pending = after.is_none();
    let mut lines = vec![
        row(
            "model",
            cell(before, &|r| value(model_name(r))),
            if pending {
                Span::styled("running…", theme::WARN)
            } else {
                cell(after, &|r| value(model_name(r)))
            },
        ),
        row("verdict", cell(before, &verdict), cell(after, &verdict)),
        row("ALT", cell(before, &|r| value(alt(r))), cell(after, &|r| value(alt(r)))),
        row(
            "edges",
            cell(before, &|r| value(r.edge_excursions.to_string())),
            cell(after, &|r| value(r.edge_excursions.to_string())),
        ),
    ];
    let laps = before.map_or(0, |r| r.laps.len()).max(after.map_or(0, |r| r.laps.len()));
    let lap = |r: Option<&EvalReport>, i: usize| {
        r.and_then(|r| r.laps.get(i)).map_or_else(
            || Span::styled("-", theme::LABEL),
            |l| {
                let crash = if l.collisions > 0 { " crash" } else { "" };
                Span::styled(format!("{:.2}{crash}", l.time_s), theme::VALUE)
            },
        )
    };
    for i in 0..laps.min(usize::from(area.height).saturating_sub(lines.len())) {
        lines.push(row(&format!("lap {}", i + 1), lap(before, i), lap(after, i)));
    }
    Paragraph::new(lines).render(area, buf);
}
