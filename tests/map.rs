//! The track map over the drive screen: the track to scale, the car where the simulator puts
//! it, and the recent incidents marked at their distance along the lap.

mod drive_support;

use drive_support::*;
use pitwall::sim::race::{Incident, IncidentKind};
use pitwall::sim::track::TrackMap;
use ratatui::style::Color;

/// The drive screen on the speedway, its map known, the car 4 s down the front straight, a
/// collision 600 m and an edge excursion 1,800 m into the lap.
fn mapped_app() -> App {
    let mut app = app();
    let track = Track::builtin("speedway").unwrap();
    let map = std::sync::Arc::new(TrackMap::of(&track));
    app.update(0.1, Event::Link(LinkEvent::Ready(speedway_info(track.length(), Some(map)))));
    let mut frame = sim_frame(4.0, DrivenBy::Expert, Controls::default());
    let at = |kind, s_m: f64| Incident {
        kind,
        lap: 1,
        s_m,
        segment: track.segment_at(s_m),
        t_s: 1.0,
        before: None,
    };
    frame.incidents =
        vec![at(IncidentKind::Collision, 600.0), at(IncidentKind::EdgeExcursion, 1800.0)];
    app.update(1.0, Event::Link(LinkEvent::Frame(Box::new(frame))));
    app
}

/// The cells of the map (below its title, whose legend shows the symbols too) that show
/// `symbol` in `color`, as (column, row).
fn cells_with(backend: &TestBackend, symbol: &str, color: Color) -> Vec<(u16, u16)> {
    let buffer = backend.buffer();
    let title = text_of(backend).lines().position(|l| l.contains("m closes")).expect("the map");
    let mut found = Vec::new();
    for y in title as u16 + 1..buffer.area.height {
        for x in 0..buffer.area.width {
            let cell = &buffer[(x, y)];
            if cell.symbol() == symbol && cell.fg == color {
                found.push((x, y));
            }
        }
    }
    found
}

/// Whether two world points and their cells agree on which is further right and further up
/// (rows count down), wherever the points are far enough apart to tell.
fn same_side(world: ([f64; 2], [f64; 2]), cells: ((u16, u16), (u16, u16))) -> bool {
    let ([ax, ay], [bx, by]) = world;
    let ((ac, ar), (bc, br)) = cells;
    let x_ok = (ax - bx).abs() < 100.0 || (ax < bx) == (ac < bc);
    let y_ok = (ay - by).abs() < 100.0 || (ay < by) == (ar > br);
    x_ok && y_ok
}

#[test]
fn the_map_draws_the_track_the_car_and_where_things_went_wrong() {
    let mut app = mapped_app();
    app.update(2.0, char_key('m'));
    assert!(app.show_map);
    let backend = screen(&app, 80, 24);
    insta::assert_snapshot!("map_80x24", backend);
    let car = cells_with(&backend, "●", Color::Cyan);
    let collision = cells_with(&backend, "✖", Color::LightRed);
    let excursion = cells_with(&backend, "✖", Color::LightYellow);
    assert_eq!((car.len(), collision.len(), excursion.len()), (1, 1, 1), "one of each");
    let map = app.link.as_ref().unwrap().map.clone().unwrap();
    let truth = app.last_frame.as_ref().unwrap().frame.truth.unwrap();
    let car_at = [truth.x, truth.y];
    let (collision_at, excursion_at) = (map.point_at(600.0), map.point_at(1800.0));
    assert!(same_side((car_at, collision_at), (car[0], collision[0])), "car and collision");
    assert!(same_side((car_at, excursion_at), (car[0], excursion[0])), "car and excursion");
    assert!(
        same_side((collision_at, excursion_at), (collision[0], excursion[0])),
        "collision and excursion"
    );
    app.update(3.0, char_key('m'));
    assert!(!app.show_map, "m closes it");
}

#[test]
fn a_simulator_without_a_track_has_no_map() {
    let mut app = app();
    app.update(1.0, char_key('m'));
    assert!(!app.show_map);
    assert!(app.log.back().unwrap().1.contains("no track map"), "{:?}", app.log.back());
}
