//! A one-line gauge that shows two values on one scale: the expert's input (`|`) and the
//! executed command (the bar), so a glance tells whether the car does what the hands say.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::widgets::Widget;

use crate::tui::theme;

/// Two values on a `lo..hi` scale; a centered scale (steering) fills from the middle.
#[derive(Debug, Clone, Copy)]
pub struct DualGauge {
    /// Lower end of the scale.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// The executed value (the bar).
    pub executed: f64,
    /// The expert's value (the marker), when the expert gives one.
    pub expert: Option<f64>,
}

impl DualGauge {
    fn column(&self, v: f64, width: u16) -> u16 {
        let f = ((v - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0);
        ((f * f64::from(width.saturating_sub(1))).round() as u16).min(width.saturating_sub(1))
    }
}

impl Widget for DualGauge {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if area.width < 3 || area.height == 0 {
            return;
        }
        let y = area.y;
        let w = area.width;
        let zero = self.column(0.0_f64.clamp(self.lo, self.hi), w);
        let at = self.column(self.executed, w);
        let (from, to) = if at < zero { (at, zero) } else { (zero, at) };
        for x in 0..w {
            let symbol = if (from..=to).contains(&x) && at != zero {
                "█"
            } else if x == zero {
                "┊"
            } else {
                "·"
            };
            let style =
                if symbol == "█" { Style::new().fg(theme::EXECUTED) } else { theme::BORDER };
            buf[(area.x + x, y)].set_symbol(symbol).set_style(style);
        }
        if let Some(e) = self.expert {
            let x = self.column(e, w);
            buf[(area.x + x, y)].set_symbol("┃").set_style(Style::new().fg(theme::EXPERT));
        }
    }
}
