//! The scripted expert and the grip limits: the method's operating points, clean laps, race
//! laps, and determinism.

use std::sync::Arc;

use pitwall::sim::car::MPS_PER_MPH;
use pitwall::sim::expert::{Expert, ExpertConfig, LinePolicy, SpeedMode};
use pitwall::sim::run::{Pacing, RunOptions, RunReport, run_expert};
use pitwall::sim::simulator::{CameraRequest, SimConfig, Simulator};
use pitwall::sim::track::Track;

fn cruise(track: &str, mph: f64, line: LinePolicy, seed: u64, laps: u32) -> RunReport {
    run_expert(
        &options(track, SpeedMode::Cruise { set_mps: mph * MPS_PER_MPH }, mph, line, seed, laps),
        |_, _| std::ops::ControlFlow::Continue(()),
    )
}

fn options(
    track: &str,
    speed: SpeedMode,
    cap: f64,
    line: LinePolicy,
    seed: u64,
    laps: u32,
) -> RunOptions {
    RunOptions {
        track: Track::builtin(track).unwrap(),
        sim: SimConfig { speed_cap_mph: cap, ..SimConfig::default() },
        expert: ExpertConfig { speed, line, seed, ..ExpertConfig::default() },
        laps,
        cameras: CameraRequest::NONE,
        pacing: Pacing::Headless,
    }
}

/// Drives one lap at a set speed in one line and returns (collisions, excursions, the lowest
/// speed in the turns once up to speed).
fn hold(track: &Arc<Track>, mph: f64, line: LinePolicy) -> (u32, u32, f64) {
    let cfg = SimConfig { speed_cap_mph: mph, ..SimConfig::default() };
    let mut sim = Simulator::new(track.clone(), cfg);
    // Start a straight's length before the first turn at speed, so every turn is taken at speed.
    sim.place(0.0, 0.0, mph * MPS_PER_MPH);
    let expert_cfg = ExpertConfig {
        speed: SpeedMode::Cruise { set_mps: mph * MPS_PER_MPH },
        line,
        ..ExpertConfig::default()
    };
    let mut expert = Expert::new(track, expert_cfg, cfg.car, mph * MPS_PER_MPH);
    let turns = track.turns();
    let mut min_in_turns = f64::INFINITY;
    while sim.race().laps().is_empty() && sim.time() < 600.0 {
        let c = expert.control(&sim);
        sim.step(c);
        if turns.iter().any(|r| r.contains(sim.track_point().s)) {
            min_in_turns = min_in_turns.min(sim.car().state.speed / MPS_PER_MPH);
        }
    }
    (sim.race().total_collisions(), sim.race().total_excursions(), min_in_turns)
}

/// `holds` mph stays clean at full speed through every turn in each line; `fails` mph cannot:
/// the car collides, crosses an edge, or has to lose 2 mph in a turn.
fn assert_operating_point(track: &str, lines: &[LinePolicy], holds: f64, fails: f64) {
    let track = Track::builtin(track).unwrap();
    for &line in lines {
        let (collisions, excursions, min) = hold(&track, holds, line);
        assert_eq!((collisions, excursions), (0, 0), "{line:?} at {holds}");
        assert!(min > holds - 1.0, "{line:?} at {holds} dropped to {min}");
        let (collisions, excursions, min) = hold(&track, fails, line);
        assert!(
            collisions > 0 || excursions > 0 || min < fails - 2.0,
            "{line:?} held {fails}: min {min}"
        );
    }
}

#[test]
fn speedway_holds_80_mph_through_the_turns_in_either_lane_but_not_90() {
    assert_operating_point(
        "speedway",
        &[LinePolicy::Lane(0), LinePolicy::Lane(1), LinePolicy::Center],
        80.0,
        90.0,
    );
}

#[test]
fn technical_holds_60_mph_through_the_tightest_turn_but_not_70() {
    assert_operating_point("technical", &[LinePolicy::Lane(0), LinePolicy::Lane(1)], 60.0, 70.0);
}

#[test]
fn the_diverse_expert_drives_clean_laps_at_the_methods_speeds() {
    for (track, mph) in [("speedway", 80.0), ("technical", 60.0), ("lake", 30.0)] {
        for seed in [1, 2] {
            let report = cruise(track, mph, LinePolicy::Diverse, seed, 2);
            assert!(report.completed, "{track} seed {seed}");
            for lap in &report.laps {
                assert_eq!(lap.collisions, 0, "{track} seed {seed}: {lap:?}");
                assert_eq!(lap.edge_excursions, 0, "{track} seed {seed}: {lap:?}");
            }
        }
    }
}

#[test]
fn the_diverse_expert_uses_both_lanes_and_goes_near_the_edges() {
    let track = Track::builtin("speedway").unwrap();
    let cfg = SimConfig { speed_cap_mph: 80.0, ..SimConfig::default() };
    let mut sim = Simulator::new(track.clone(), cfg);
    let expert_cfg = ExpertConfig {
        speed: SpeedMode::Cruise { set_mps: 80.0 * MPS_PER_MPH },
        seed: 3,
        ..ExpertConfig::default()
    };
    let mut expert = Expert::new(&track, expert_cfg, cfg.car, 80.0 * MPS_PER_MPH);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    while sim.race().laps().len() < 3 {
        let c = expert.control(&sim);
        sim.step(c);
        lo = lo.min(sim.track_point().d);
        hi = hi.max(sim.track_point().d);
    }
    let hw = track.width / 2.0;
    assert!(hi > 2.5 && lo < -2.5, "both lanes: {lo}..{hi}");
    assert!(hi > hw - 2.0 || lo < -(hw - 2.0), "near an edge: {lo}..{hi}");
}

#[test]
fn race_mode_is_clean_and_faster_than_the_constant_speed_laps() {
    for (track, mph) in [("speedway", 80.0), ("technical", 60.0)] {
        let constant = cruise(track, mph, LinePolicy::Lane(1), 1, 2);
        let race = run_expert(
            &options(track, SpeedMode::Race, 120.0, LinePolicy::Lane(1), 1, 2),
            |_, _| std::ops::ControlFlow::Continue(()),
        );
        assert!(race.completed);
        assert!(race.laps.iter().all(|l| l.collisions == 0), "{track}: {:?}", race.laps);
        // Flying laps (the second) compare without the standing start.
        assert!(
            race.laps[1].time_s < constant.laps[1].time_s,
            "{track}: race {} vs {}",
            race.laps[1].time_s,
            constant.laps[1].time_s
        );
        assert!(race.max_speed_mph > mph + 10.0, "{track}: full throttle on the straights");
    }
}

#[test]
fn the_same_seed_gives_the_same_laps_and_another_seed_other_laps() {
    let a = cruise("technical", 60.0, LinePolicy::Diverse, 7, 1);
    let b = cruise("technical", 60.0, LinePolicy::Diverse, 7, 1);
    let c = cruise("technical", 60.0, LinePolicy::Diverse, 8, 1);
    assert_eq!(a.laps[0].time_s.to_bits(), b.laps[0].time_s.to_bits());
    assert_eq!(a.frames, b.frames);
    assert_ne!(a.laps[0].time_s.to_bits(), c.laps[0].time_s.to_bits());
}
