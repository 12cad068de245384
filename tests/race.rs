//! Race control: laps only from forward crossings of the line, the edge check, collisions.

use pitwall::sim::Controls;
use pitwall::sim::car::MPS_PER_MPH;
use pitwall::sim::race::{CollisionKind, Footprint, RaceControl};
use pitwall::sim::simulator::{SimConfig, Simulator};
use pitwall::sim::track::{Track, TrackPoint};

fn footprint(s: f64, d: f64) -> Footprint {
    Footprint {
        at: TrackPoint { s, d },
        relative_heading: 0.0,
        wheels: [1.35, 0.8],
        body: [2.25, 0.95],
    }
}

#[test]
fn creeping_back_and_forth_over_the_line_counts_no_lap() {
    let track = Track::builtin("speedway").unwrap();
    let l = track.length();
    let mut race = RaceControl::new(&track, 0.0, 0.0);
    let mut t = 0.0;
    for cycle in 0..50 {
        for k in -20..=20 {
            // Oscillate from 2 m behind the line to 2 m past it, over and over.
            let x = f64::from(if cycle % 2 == 0 { k } else { -k }) * 0.1;
            t += 0.01;
            let ev = race.update(&track, t, 0.01, &footprint(x.rem_euclid(l), 0.0), 5.0);
            assert!(ev.lap.is_none(), "lap counted at cycle {cycle}");
        }
    }
    assert!(race.laps().is_empty());
}

#[test]
fn a_full_forward_lap_counts_once_and_a_backward_lap_never() {
    let track = Track::builtin("speedway").unwrap();
    let l = track.length();
    let mut race = RaceControl::new(&track, 0.0, 0.0);
    let mut t = 0.0;
    // Backwards a whole lap: nothing, and the deficit must be made up before the next lap.
    for i in 1..=2600 {
        t += 0.01;
        let s = (-(f64::from(i)) * l / 2600.0).rem_euclid(l);
        assert!(race.update(&track, t, 0.01, &footprint(s, 0.0), 20.0).lap.is_none());
    }
    let mut laps = 0;
    for i in 1..=2 * 2600 + 10 {
        t += 0.01;
        let s = (f64::from(i) * l / 2600.0).rem_euclid(l);
        if race.update(&track, t, 0.01, &footprint(s, 0.0), 20.0).lap.is_some() {
            laps += 1;
        }
    }
    assert_eq!(laps, 1, "two forward laps after one backward lap make one lap");
    for i in 1..=2600 {
        t += 0.01;
        let s = (f64::from(i) * l / 2600.0 + 10.0 * l / 2600.0).rem_euclid(l);
        race.update(&track, t, 0.01, &footprint(s, 0.0), 20.0);
    }
    assert_eq!(race.laps().len(), 2);
    assert!((race.laps()[1].time_s - 26.0).abs() < 0.05, "lap time {}", race.laps()[1].time_s);
}

#[test]
fn an_excursion_starts_when_a_wheel_crosses_the_edge_and_is_counted_once() {
    let track = Track::builtin("speedway").unwrap();
    let hw = track.width / 2.0;
    let mut race = RaceControl::new(&track, 0.0, 0.0);
    let mut starts = 0;
    let mut t = 0.0;
    // Wheels are 0.8 m either side of the car's centre.
    for (i, d) in [hw - 1.0, hw - 0.85, hw - 0.75, hw - 0.5, hw - 0.7, hw - 0.9, hw - 1.2, hw - 0.6]
        .iter()
        .enumerate()
    {
        t += 0.01;
        let ev = race.update(&track, t, 0.01, &footprint(10.0 + i as f64, *d), 30.0);
        starts += u32::from(ev.excursion_started);
    }
    assert_eq!(starts, 2);
    assert_eq!(race.total_excursions(), 2);
    assert!(
        (race.current_lap().edge_time_s - 0.04).abs() < 1e-9,
        "{}",
        race.current_lap().edge_time_s
    );
}

#[test]
fn hitting_the_wall_is_a_collision_and_the_car_is_reset_onto_the_track() {
    let track = Track::builtin("speedway").unwrap();
    let mut sim =
        Simulator::new(track.clone(), SimConfig { speed_cap_mph: 60.0, ..SimConfig::default() });
    // On the front straight at 50 mph, steering hard towards the outer wall (the right side).
    sim.place(100.0, -3.0, 50.0 * MPS_PER_MPH);
    let mut hit = None;
    for _ in 0..500 {
        if let Some(kind) =
            sim.step(Controls { steering: 0.3, throttle: 0.5, brake: 0.0 }).collision
        {
            hit = Some(kind);
            break;
        }
    }
    assert_eq!(hit, Some(CollisionKind::Wall));
    assert_eq!(sim.car().state.speed, 0.0, "the car stops");
    assert!(sim.track_point().d.abs() < 0.1, "reset onto the centerline: {}", sim.track_point().d);
    assert_eq!(sim.race().total_collisions(), 1);
    let truth = sim.truth();
    assert!(truth.collision, "the next frame reports the collision");
}

#[test]
fn leaving_the_run_off_where_there_is_no_wall_is_a_collision() {
    let track = Track::builtin("technical").unwrap();
    let mut sim = Simulator::new(track, SimConfig { speed_cap_mph: 60.0, ..SimConfig::default() });
    sim.place(100.0, 0.0, 20.0);
    let mut hit = None;
    for _ in 0..1000 {
        if let Some(kind) =
            sim.step(Controls { steering: -0.2, throttle: 0.3, brake: 0.0 }).collision
        {
            hit = Some(kind);
            break;
        }
    }
    assert_eq!(hit, Some(CollisionKind::OffCourse));
    assert!(sim.race().total_excursions() >= 1, "it crossed the edge line on the way");
}

/// Drives straight for three seconds, then steers full left until it leaves the track.
struct IntoTheInfield;

impl pitwall::sim::run::Driver for IntoTheInfield {
    fn control(&mut self, sim: &Simulator, _: Option<&pitwall::sim::Frame>) -> Controls {
        let steering = if sim.time() > 3.0 { 1.0 } else { 0.0 };
        Controls { steering, throttle: 0.7, brake: 0.0 }
    }
}

#[test]
fn a_run_places_each_incident_on_the_lap_and_names_its_segment() {
    use pitwall::sim::race::IncidentKind;
    use pitwall::sim::run::{Pacing, RunOptions, run};
    use std::ops::ControlFlow;

    let track = Track::builtin("speedway").unwrap();
    let options = RunOptions {
        track: track.clone(),
        sim: SimConfig { speed_cap_mph: 40.0, ..SimConfig::default() },
        expert: pitwall::sim::expert::ExpertConfig::default(),
        laps: 1,
        cameras: pitwall::sim::simulator::CameraRequest::NONE,
        pacing: Pacing::Headless,
    };
    // Where the car stood in the first frame after its collision: it is put back at rest where
    // it left the track, so the frame shows the collision's place.
    let mut collided_at = None;
    let report = run(&options, &mut IntoTheInfield, |frame, _| {
        let truth = frame.truth.expect("the built-in sim knows the truth");
        if truth.collision {
            collided_at = Some(truth.s);
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    });
    let s = collided_at.expect("steering full left leaves the track");
    let collisions: Vec<_> =
        report.incidents.iter().filter(|i| i.kind == IncidentKind::Collision).collect();
    assert_eq!(collisions.len(), 1, "{:?}", report.incidents);
    let collision = collisions[0];
    assert_eq!(collision.lap, 1);
    assert!((collision.s_m - s).abs() < 0.5, "at {} m, the frame shows {s} m", collision.s_m);
    assert_eq!(collision.segment, track.segment_at(s));
    let first = &report.incidents[0];
    assert_eq!(first.kind, IncidentKind::EdgeExcursion, "a wheel crosses the edge line first");
    assert!(first.t_s < collision.t_s && first.s_m <= collision.s_m);
}
