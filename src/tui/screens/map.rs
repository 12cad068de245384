//! The track map over the drive screen: the track to scale in braille dots (its edge lines,
//! the start/finish line across it), the car where the simulator says it is, and a mark where
//! each recent edge excursion (yellow) and collision (red) happened; the newest marks are
//! bright, older ones dim. The failure picked for practice is a magenta diamond.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Color;
use ratatui::symbols::Marker;
use ratatui::widgets::Widget;
use ratatui::widgets::canvas::{Canvas, Line, Points};

use super::overlays::popup;
use crate::sim::race::IncidentKind;
use crate::sim::track::TrackMap;
use crate::tui::app::App;

/// Marks drawn bright; older ones are dim.
const RECENT: usize = 10;

/// Draws the map in a popup over `area`.
pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let Some(map) = app.link.as_ref().and_then(|l| l.map.as_deref()) else { return };
    let (w, h) = (area.width.saturating_sub(4).max(20), area.height.saturating_sub(2).max(8));
    let selected = app.practice.as_ref().map(|p| p.stretch.failure.id).or(app.selected_failure);
    let title = match selected {
        Some(id) => format!("{}: car ●, collision ✖, edge ✖, #{id} ◆ magenta; m closes", map.name),
        None => format!("{}: car ●, collision ✖ red, edge ✖ yellow; m closes", map.name),
    };
    let inner = popup(area, w, h, &title, buf);
    // Equal metres per dot both ways: a braille cell is 2 dots wide and 4 high, and a terminal
    // cell is about twice as high as it is wide, so a dot is as wide as it is high.
    let [[x0, y0], [x1, y1]] = map.bounds;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let dots = (f64::from(inner.width) * 2.0, f64::from(inner.height) * 4.0);
    let scale = ((x1 - x0) / dots.0).max((y1 - y0) / dots.1) * 1.05;
    let (hw, hh) = (0.5 * dots.0 * scale, 0.5 * dots.1 * scale);
    let car = app.last_frame.as_ref().and_then(|f| f.frame.truth).map(|t| (t.x, t.y));
    let marks: Vec<(IncidentKind, [f64; 2], bool)> = app
        .incidents
        .iter()
        .enumerate()
        .map(|(i, failure)| {
            let recent = i + RECENT >= app.incidents.len();
            (failure.incident.kind, map.point_at(failure.incident.s_m), recent)
        })
        .collect();
    let chosen =
        app.incidents.iter().find(|f| Some(f.id) == selected).map(|f| map.point_at(f.incident.s_m));
    Canvas::default()
        .marker(Marker::Braille)
        .x_bounds([cx - hw, cx + hw])
        .y_bounds([cy - hh, cy + hh])
        .paint(|ctx| {
            outline(ctx, map);
            ctx.layer();
            for &(kind, [x, y], recent) in &marks {
                let color = match (kind, recent) {
                    (IncidentKind::Collision, true) => Color::LightRed,
                    (IncidentKind::Collision, false) => Color::Red,
                    (IncidentKind::EdgeExcursion, true) => Color::LightYellow,
                    (IncidentKind::EdgeExcursion, false) => Color::Yellow,
                };
                ctx.print(x, y, ratatui::text::Span::styled("✖", color));
            }
            if let Some([x, y]) = chosen {
                ctx.print(x, y, ratatui::text::Span::styled("◆", Color::LightMagenta));
            }
            if let Some((x, y)) = car {
                ctx.print(x, y, ratatui::text::Span::styled("●", Color::Cyan));
            }
        })
        .render(inner, buf);
}

fn outline(ctx: &mut ratatui::widgets::canvas::Context<'_>, map: &TrackMap) {
    for edge in [&map.left, &map.right] {
        ctx.draw(&Points { coords: edge, color: Color::Gray });
    }
    let [[ax, ay], [bx, by]] = map.start;
    ctx.draw(&Line { x1: ax, y1: ay, x2: bx, y2: by, color: Color::White });
}
