//! The world's cost: the renderer with each of the world's features on its own, the presets,
//! and the headless expert lap and three-camera rendering in the `realistic` world, beside the
//! plain numbers the render and sim parts take.

use std::ops::ControlFlow;
use std::time::Instant;

use super::{BenchReport, Effort, expert_lap, lap_poses, measured, median};
use crate::sim::camera::{CameraId, Moment, Renderer};
use crate::sim::run::run_expert;
use crate::sim::track::Track;
use crate::sim::world::{World, WorldPreset};

/// The features one at a time, as world-file fields over the plain world.
const FEATURES: [(&str, &str); 6] = [
    ("sun", "light = \"sun\"\nshadows = 1\nsun_elevation_deg = 30\n"),
    ("rain", "rain = 0.8\n"),
    ("wear", "surface_wear = 1\nline_wear = 0.7\n"),
    (
        "camera",
        "exposure_drift_stops = 0.5\nwhite_balance_drift = 0.1\nsensor_noise = 0.03\n\
         vignette = 0.6\nsuspension_pitch_deg = 0.8\ncamera_mismatch = 1\n",
    ),
    ("verge", "verge_variety = 1\n"),
    ("motion", "suspension_roll_deg = 3\nshutter_ms = 12\n"),
];

/// Median milliseconds to render the center camera around the lap in `world`.
fn one_camera_ms(track: &Track, world: World, effort: Effort) -> f64 {
    let track = track.in_world(world);
    let poses = lap_poses(&track);
    let mut renderer = Renderer::new();
    // The first frame bakes the ground map: time what a lap of frames costs after it.
    let _ = renderer.render_at(&track, poses[0], Moment::default(), CameraId::Center, false);
    let mut times = Vec::new();
    let started = Instant::now();
    while started.elapsed().as_secs_f64() < effort.seconds(1.5) {
        let i = times.len();
        // At speed in a steady turn (0.4 g), so the body rolls and the ground smears.
        let moment = Moment { t_s: i as f64 * 0.1, speed_mps: 30.0, lap: 0, lateral_mps2: 4.0 };
        let t = Instant::now();
        let image =
            renderer.render_at(&track, poses[i % poses.len()], moment, CameraId::Center, false);
        times.push(t.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(image);
    }
    median(&mut times)
}

/// Fills the world's keys of `report`.
pub(super) fn run(track: &Track, effort: Effort, report: &mut BenchReport) {
    let world = |fields: &str| World::from_toml(&format!("seed = 1\n{fields}"), "bench");
    for (name, fields) in FEATURES {
        let ms = world(fields).map_or(f64::NAN, |w| one_camera_ms(track, w, effort));
        let slot = match name {
            "sun" => &mut report.render_1cam_ms_p50_sun,
            "rain" => &mut report.render_1cam_ms_p50_rain,
            "wear" => &mut report.render_1cam_ms_p50_wear,
            "verge" => &mut report.render_1cam_ms_p50_verge,
            "motion" => &mut report.render_1cam_ms_p50_motion,
            _ => &mut report.render_1cam_ms_p50_camera,
        };
        *slot = measured(&format!("render_1cam_ms_p50_{name}"), ms);
    }
    let realistic = World { seed: Some(1), ..World::preset(WorldPreset::Realistic) };
    let hard = World { seed: Some(1), ..World::preset(WorldPreset::Hard) };
    report.render_1cam_ms_p50_realistic =
        measured("render_1cam_ms_p50_realistic", one_camera_ms(track, realistic.clone(), effort));
    report.render_1cam_ms_p50_hard =
        measured("render_1cam_ms_p50_hard", one_camera_ms(track, hard, effort));

    let track = track.in_world(realistic);
    let poses = lap_poses(&track);
    let mut renderer = Renderer::new();
    let started = Instant::now();
    let mut frames = 0usize;
    while started.elapsed().as_secs_f64() < effort.seconds(3.0) {
        let moment =
            Moment { t_s: frames as f64 * 0.1, speed_mps: 30.0, lap: 0, lateral_mps2: 4.0 };
        for id in CameraId::ALL {
            std::hint::black_box(renderer.render_at(
                &track,
                poses[frames % poses.len()],
                moment,
                id,
                false,
            ));
        }
        frames += 1;
    }
    report.render_fps_3cam_realistic = Some(frames as f64 / started.elapsed().as_secs_f64());
    let lap = run_expert(&expert_lap(&track), |f, _| {
        std::hint::black_box(f);
        ControlFlow::Continue(())
    });
    report.sim_realtime_factor_realistic =
        measured("sim_realtime_factor_realistic", lap.realtime_factor());
}
