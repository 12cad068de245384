//! The dataset diagnostics pop-up: steering histogram and the shares that matter.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget};

use super::app::ReviewApp;
use crate::recording::stats::NEAR_ZERO_STEERING;
use crate::tui::screens::overlays::popup;
use crate::tui::theme;

/// Draws the panel over `area`.
pub fn render(app: &ReviewApp, area: Rect, buf: &mut Buffer) {
    let d = &app.diagnostics;
    let inner = popup(area, 70, 18, "dataset diagnostics", buf);
    let mut lines = vec![Line::styled("steering histogram (kept frames), -1 .. +1:", theme::LABEL)];
    let max = d.histogram.iter().copied().max().unwrap_or(0).max(1);
    let bars = "▁▂▃▄▅▆▇█";
    let strip: String = d
        .histogram
        .iter()
        .map(|&c| {
            if c == 0 {
                ' '
            } else {
                bars.chars().nth((c * 7).div_ceil(max).min(7)).unwrap_or('█')
            }
        })
        .flat_map(|c| [c, c])
        .collect();
    lines.push(Line::styled(format!("  {strip}"), theme::VALUE));
    lines.push(Line::from(vec![
        Span::styled(format!("near zero (|s| < {NEAR_ZERO_STEERING}): "), theme::LABEL),
        Span::styled(format!("{:.1}%", 100.0 * d.near_zero), theme::VALUE),
    ]));
    lines.push(Line::from(vec![
        Span::styled("deleted: ", theme::LABEL),
        Span::styled(format!("{:.1}%", 100.0 * d.deleted), theme::VALUE),
        Span::styled("   relabelled: ", theme::LABEL),
        Span::styled(format!("{:.1}%", 100.0 * d.relabelled), theme::VALUE),
    ]));
    if d.frames_per_lap.is_empty() {
        lines.push(Line::styled("frames per lap: no lap data (Udacity log)", theme::LABEL));
    } else {
        let laps: Vec<String> =
            d.frames_per_lap.iter().map(|(l, n)| format!("{}:{n}", l + 1)).collect();
        lines.push(Line::styled(format!("frames per lap: {}", laps.join("  ")), theme::LABEL));
    }
    if let Some(q) = &d.quantised {
        lines.push(Line::styled(format!("warning: {q}"), theme::WARN));
    }
    Paragraph::new(lines).wrap(ratatui::widgets::Wrap { trim: false }).render(inner, buf);
}
