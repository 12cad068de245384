//! Track loading: the built-in tracks meet their specifications, any track loads from a path,
//! and broken files fail with an error that names the file and the problem.

use std::path::Path;

use pitwall::sim::track::{METERS_PER_MILE, Track, TrackError};

fn fixture(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

#[test]
fn built_in_tracks_have_their_specified_lengths_and_turns() {
    let speedway = Track::builtin("speedway").unwrap();
    assert!(
        (speedway.length_miles() - 1.6).abs() <= 0.08,
        "speedway {} mi",
        speedway.length_miles()
    );
    assert_eq!(speedway.turns().len(), 4);
    assert!(!speedway.walls.is_empty(), "the speedway has an outer wall");

    let technical = Track::builtin("technical").unwrap();
    assert!(
        (technical.length_miles() - 2.3).abs() <= 0.115,
        "technical {} mi",
        technical.length_miles()
    );
    let signs: Vec<f64> = technical
        .turns()
        .iter()
        .map(|r| technical.line.curvature_at(0.5 * (r.from + r.to)).signum())
        .collect();
    assert!(signs.contains(&1.0) && signs.contains(&-1.0), "left and right turns: {signs:?}");
    // Hairpins: some turn sweeps close to 180 degrees.
    let sweep = |r: &pitwall::sim::track::LapRange| {
        let n = ((r.to - r.from) / technical.line.spacing) as usize;
        (0..n)
            .map(|k| {
                technical.line.curvature_at(r.from + k as f64 * technical.line.spacing).abs()
                    * technical.line.spacing
            })
            .sum::<f64>()
    };
    assert!(
        technical.turns().iter().filter(|r| sweep(r) > 170f64.to_radians()).count() >= 2,
        "two hairpins"
    );

    let lake = Track::builtin("lake").unwrap();
    let miles = lake.length() / METERS_PER_MILE;
    assert!((0.85..=1.2).contains(&miles), "lake {miles} mi");
    assert!(lake.turns().len() >= 5, "winding: {} turns", lake.turns().len());
}

#[test]
fn the_start_line_is_at_s_zero_facing_the_given_direction() {
    let t = Track::load(&fixture("oval.toml")).unwrap();
    let p = t.line.position(0.0);
    assert!((p[0] - 100.0).abs() < 0.5 && p[1].abs() < 0.5, "start at {p:?}");
    assert!(t.line.heading_at(0.0).abs() < 0.05, "heading {}", t.line.heading_at(0.0));
    // The same loop driven the other way round.
    let text = std::fs::read_to_string(fixture("oval.toml"))
        .unwrap()
        .replace("heading_deg = 0", "heading_deg = 180");
    let reversed = Track::from_toml(&text, "reversed").unwrap();
    assert!((reversed.line.heading_at(0.0).abs() - std::f64::consts::PI).abs() < 0.05);
    // Outer wall: the loop runs counterclockwise, so outer is the right side.
    assert!(t.walls.iter().all(|w| w.side < 0.0));
    assert!(t.wall_at(200.0, -1.0).is_some() && t.wall_at(50.0, -1.0).is_none());
}

#[test]
fn resolve_takes_built_in_names_and_paths_and_names_unknown_tracks() {
    assert_eq!(Track::resolve("lake").unwrap().name, "lake");
    assert_eq!(Track::resolve(fixture("oval.toml").to_str().unwrap()).unwrap().name, "oval");
    let err = Track::resolve("monza").unwrap_err().to_string();
    assert!(err.contains("monza") && err.contains("speedway"), "{err}");
}

#[test]
fn a_syntax_error_names_the_file_and_the_line() {
    let err = Track::load(&fixture("bad_syntax.toml")).unwrap_err();
    assert!(matches!(err, TrackError::Parse { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains("bad_syntax.toml"), "{msg}");
    assert!(msg.contains("line 3"), "{msg}");
}

#[test]
fn impossible_tracks_name_the_field_and_the_problem() {
    let base = std::fs::read_to_string(fixture("oval.toml")).unwrap();
    let cases = [
        (base.replace("width_m = 10.0", "width_m = 1.0"), "width_m"),
        (base.replace("points = [[0, 0], [100, 0], [200, 0], [260, 60], [200, 120], [100, 120], [0, 120], [-60, 60]]", "points = [[0, 0], [100, 0], [50, 50]]"), "points"),
        (base.replace("position = [100, 0]", "position = [100, 500]"), "start.position"),
        (base.replace("to_m = 300.0", "to_m = 9000.0"), "walls[0].to_m"),
        (base.replace("offset_m = 3.0", "offset_m = 30.0"), "walls[0].offset_m"),
        (base.replace("runoff_m = 8.0", "runoff_m = 8.0\nbanking = 3"), "banking"),
        // A turn of 3 m radius on a 10 m wide road would fold the road over itself.
        (base.replace("[260, 60]", "[203, 3]").replace("[200, 120]", "[200, 6]").replace("[100, 120]", "[100, 6]").replace("[0, 120]", "[0, 6]").replace("[-60, 60]", "[-3, 3]"), "radius"),
    ];
    for (text, needle) in cases {
        let path = std::env::temp_dir()
            .join(format!("pitwall-bad-{}.toml", needle.replace(['[', ']', '.'], "_")));
        std::fs::write(&path, &text).unwrap();
        let msg = Track::load(&path).unwrap_err().to_string();
        assert!(msg.contains(&path.display().to_string()), "names the file: {msg}");
        assert!(msg.contains(needle), "names {needle}: {msg}");
    }
    let missing = Track::load(Path::new("/nonexistent/track.toml")).unwrap_err().to_string();
    assert!(missing.contains("/nonexistent/track.toml"), "{missing}");
}

#[test]
fn segments_number_the_turns_along_the_lap_and_the_straights_after_them() {
    use pitwall::sim::track::Segment;
    for name in Track::builtin_names() {
        let track = Track::builtin(name).unwrap();
        let turns = track.turns();
        assert!(
            turns.windows(2).all(|w| w[0].from <= w[1].from),
            "{name}: numbered in the order they start"
        );
        for (i, turn) in turns.iter().enumerate() {
            let n = i as u32 + 1;
            let mid = if turn.from <= turn.to {
                0.5 * (turn.from + turn.to)
            } else {
                (turn.from + 1.0).rem_euclid(track.length())
            };
            assert_eq!(track.segment_at(mid), Segment::Turn(n), "{name} turn {n}");
            let after = turn.to + 1.0;
            if !turns.iter().any(|r| r.contains(after.rem_euclid(track.length()))) {
                assert_eq!(track.segment_at(after), Segment::Straight(Some(n)), "{name} after {n}");
                assert_eq!(track.segment_at(after).to_string(), format!("straight after turn {n}"));
            }
        }
    }
}
