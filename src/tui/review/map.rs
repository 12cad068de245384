//! Review's track map (`M`): the car at the cursor's frame, the session's collisions and edge
//! excursions where they happened, and the selection as a highlighted stretch of track. It
//! needs the session's track to be a built-in one and its frames to carry their distance
//! along the lap (sessions recorded on the built-in simulator do): see [`track_map_of`].
//!
//! [`track_map_of`]: super::app::track_map_of

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;

use super::app::ReviewApp;
use crate::sim::race::IncidentKind;
use crate::tui::screens::map::{MapLayers, draw};

/// Where frame `i` was on the lap, metres.
fn s_of(app: &ReviewApp, i: usize) -> Option<f64> {
    app.session.frames.get(i)?.record.as_ref()?.s_m
}

/// Draws the map over `area`.
pub fn render(app: &ReviewApp, area: Rect, buf: &mut Buffer) {
    let Some(map) = app.track_map.as_deref() else { return };
    let mut marks = Vec::new();
    let mut was_off = false;
    for (i, frame) in app.session.frames.iter().enumerate() {
        let Some(r) = &frame.record else { continue };
        let off = r.off_edge == Some(true);
        let kind = if r.collision == Some(true) {
            Some(IncidentKind::Collision)
        } else {
            (off && !was_off).then_some(IncidentKind::EdgeExcursion)
        };
        was_off = off;
        if let (Some(kind), Some(s)) = (kind, s_of(app, i)) {
            marks.push((kind, map.point_at(s), true));
        }
    }
    let stretch = app
        .selection()
        .map(|range| range.iter().filter_map(|i| s_of(app, i)).map(|s| map.point_at(s)))
        .into_iter()
        .flatten()
        .map(|[x, y]| (x, y))
        .collect();
    let layers = MapLayers {
        car: s_of(app, app.cursor).map(|s| map.point_at(s)),
        marks,
        chosen: None,
        stretch,
    };
    let title = format!(
        "{}: frame {} ●, collision ✖, edge ✖, selection magenta; M closes",
        map.name, app.cursor
    );
    draw(map, &title, &layers, area, buf);
}
