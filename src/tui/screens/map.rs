//! The track map, over the drive screen and the review screen: the track to scale in braille
//! dots (its edge lines, the start/finish line across it), the car, and a mark where each
//! edge excursion (yellow) and collision (red) happened; the newest marks are bright, older
//! ones dim. On the drive screen the car is where the simulator says and the marks are the
//! drive's recent incidents, the failure picked for practice a magenta diamond; in review the
//! car is at the cursor's frame, the marks are the session's, and the selection is a
//! highlighted stretch.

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

/// What one map shows over the track.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MapLayers {
    /// The car, in world metres.
    pub car: Option<[f64; 2]>,
    /// Incidents, oldest first, with whether each is recent.
    pub marks: Vec<(IncidentKind, [f64; 2], bool)>,
    /// One place picked out (the failure to practise).
    pub chosen: Option<[f64; 2]>,
    /// A stretch picked out (review's selection), as points along it.
    pub stretch: Vec<(f64, f64)>,
}

/// Draws the drive screen's map in a popup over `area`.
pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let Some(map) = app.link.as_ref().and_then(|l| l.map.as_deref()) else { return };
    let selected = app.practice.as_ref().map(|p| p.stretch.failure.id).or(app.selected_failure);
    let title = match selected {
        Some(id) => format!("{}: car ●, collision ✖, edge ✖, #{id} ◆ magenta; m closes", map.name),
        None => format!("{}: car ●, collision ✖ red, edge ✖ yellow; m closes", map.name),
    };
    let n = app.incidents.len();
    let layers = MapLayers {
        car: app.last_frame.as_ref().and_then(|f| f.frame.truth).map(|t| [t.x, t.y]),
        marks: (app.incidents.iter().enumerate())
            .map(|(i, f)| (f.incident.kind, map.point_at(f.incident.s_m), i + RECENT >= n))
            .collect(),
        chosen: (app.incidents.iter().find(|f| Some(f.id) == selected))
            .map(|f| map.point_at(f.incident.s_m)),
        stretch: Vec::new(),
    };
    draw(map, &title, &layers, area, buf);
}

/// Draws `map` with `layers` in a popup titled `title` over `area`.
pub fn draw(map: &TrackMap, title: &str, layers: &MapLayers, area: Rect, buf: &mut Buffer) {
    let (w, h) = (area.width.saturating_sub(4).max(20), area.height.saturating_sub(2).max(8));
    let inner = popup(area, w, h, title, buf);
    // Equal metres per dot both ways: a braille cell is 2 dots wide and 4 high, and a terminal
    // cell is about twice as high as it is wide, so a dot is as wide as it is high.
    let [[x0, y0], [x1, y1]] = map.bounds;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let dots = (f64::from(inner.width) * 2.0, f64::from(inner.height) * 4.0);
    let scale = ((x1 - x0) / dots.0).max((y1 - y0) / dots.1) * 1.05;
    let (hw, hh) = (0.5 * dots.0 * scale, 0.5 * dots.1 * scale);
    Canvas::default()
        .marker(Marker::Braille)
        .x_bounds([cx - hw, cx + hw])
        .y_bounds([cy - hh, cy + hh])
        .paint(|ctx| {
            outline(ctx, map);
            if !layers.stretch.is_empty() {
                ctx.draw(&Points { coords: &layers.stretch, color: Color::LightMagenta });
            }
            ctx.layer();
            for &(kind, [x, y], recent) in &layers.marks {
                let color = match (kind, recent) {
                    (IncidentKind::Collision, true) => Color::LightRed,
                    (IncidentKind::Collision, false) => Color::Red,
                    (IncidentKind::EdgeExcursion, true) => Color::LightYellow,
                    (IncidentKind::EdgeExcursion, false) => Color::Yellow,
                };
                ctx.print(x, y, ratatui::text::Span::styled("✖", color));
            }
            if let Some([x, y]) = layers.chosen {
                ctx.print(x, y, ratatui::text::Span::styled("◆", Color::LightMagenta));
            }
            if let Some([x, y]) = layers.car {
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
