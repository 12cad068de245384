//! `pitwall bench`: throughput of this machine, measured in this process, under stable keys
//! (the README's "Benchmarks" names each; each capability adds its own as it lands).

pub mod conv;
mod drive;
mod link;
mod model;
mod recording;
mod review;

use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::time::Instant;

use crate::sim::camera::{CameraId, CameraSpec, HEIGHT, Pose, Renderer, WIDTH, encode_jpeg};
use crate::sim::car::MPS_PER_MPH;
use crate::sim::expert::{ExpertConfig, LinePolicy, SpeedMode};
use crate::sim::run::{Pacing, RunOptions, run_expert};
use crate::sim::simulator::{CameraRequest, SimConfig};
use crate::sim::track::{Track, TrackPoint};

/// Measured numbers; rates per second, times in milliseconds.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchReport {
    /// Three-camera frames rendered per second (raw RGB).
    pub render_fps_3cam: f64,
    /// Three-camera frames rendered and JPEG-encoded per second.
    pub render_fps_3cam_jpeg: f64,
    /// Median time to render one camera.
    pub render_1cam_ms_p50: f64,
    /// Median time to JPEG-encode one camera image.
    pub jpeg_1cam_ms_p50: f64,
    /// Simulated seconds per wall second: headless expert lap, speedway, 80 mph, center camera
    /// rendered and encoded every frame.
    pub sim_realtime_factor: f64,
    /// Percent of one core the session writer is busy recording three cameras at 10 Hz.
    pub recorder_busy_pct_3cam_10hz: f64,
    /// Median time to open a 50,000-frame session (index only).
    pub session_open_50k_ms: f64,
    /// Median PilotNet forward time for one frame.
    pub infer_1_ms_p50: f64,
    /// 99th percentile PilotNet forward time for one frame.
    pub infer_1_ms_p99: f64,
    /// PilotNet forward images per second at batch 100.
    pub infer_100_images_per_s: f64,
    /// JPEG frames to network input per second, one thread.
    pub preprocess_images_per_s: f64,
    /// Training samples per second (batch 100, Adam, full steps).
    pub train_samples_per_s: f64,
    /// Median Udacity-link round trip over loopback (telemetry out, steer back), trivial policy.
    pub link_roundtrip_ms_p50: f64,
    /// 99th percentile of the same.
    pub link_roundtrip_ms_p99: f64,
    /// Telemetry messages per second one request chain sustains.
    pub link_messages_per_s: f64,
    /// Drive screen: key event to the simulator thread receiving the command, median.
    pub drive_key_to_sim_ms_p50: f64,
    /// The same, 99th percentile.
    pub drive_key_to_sim_ms_p99: f64,
    /// Drive screen: one full redraw at 80x24 (into a test buffer, no terminal write), median.
    pub drive_redraw_ms_p50: f64,
    /// The same, 99th percentile.
    pub drive_redraw_ms_p99: f64,
    /// Percent of one core the whole process uses while driving at 10 Hz with recording on.
    pub drive_cpu_pct_10hz_recording: f64,
    /// Frames per second the drive screen received meanwhile (the target is 10).
    pub drive_frames_per_s: f64,
    /// Review: open a 50,000-frame three-camera session (index, effective view, marks).
    pub review_open_50k_ms: f64,
    /// Review: one frame step, key to the new frame's image drawn, median.
    pub review_step_ms_p50: f64,
    /// The same, 99th percentile.
    pub review_step_ms_p99: f64,
    /// Review: frames drawn with their image per second at 4x (every frame is 40).
    pub review_play_4x_fps: f64,
    /// Review: frames the 4x playhead passed without drawing them with their image.
    pub review_play_4x_dropped: f64,
}

impl BenchReport {
    /// A human-readable table.
    pub fn table(&self) -> String {
        let mut out = String::new();
        let rows = [
            ("render_fps_3cam", self.render_fps_3cam, "frames/s"),
            ("render_fps_3cam_jpeg", self.render_fps_3cam_jpeg, "frames/s"),
            ("render_1cam_ms_p50", self.render_1cam_ms_p50, "ms"),
            ("jpeg_1cam_ms_p50", self.jpeg_1cam_ms_p50, "ms"),
            ("sim_realtime_factor", self.sim_realtime_factor, "x"),
            ("recorder_busy_pct_3cam_10hz", self.recorder_busy_pct_3cam_10hz, "% of a core"),
            ("session_open_50k_ms", self.session_open_50k_ms, "ms"),
            ("infer_1_ms_p50", self.infer_1_ms_p50, "ms"),
            ("infer_1_ms_p99", self.infer_1_ms_p99, "ms"),
            ("infer_100_images_per_s", self.infer_100_images_per_s, "images/s"),
            ("preprocess_images_per_s", self.preprocess_images_per_s, "images/s"),
            ("train_samples_per_s", self.train_samples_per_s, "samples/s"),
            ("link_roundtrip_ms_p50", self.link_roundtrip_ms_p50, "ms"),
            ("link_roundtrip_ms_p99", self.link_roundtrip_ms_p99, "ms"),
            ("link_messages_per_s", self.link_messages_per_s, "messages/s"),
            ("drive_key_to_sim_ms_p50", self.drive_key_to_sim_ms_p50, "ms"),
            ("drive_key_to_sim_ms_p99", self.drive_key_to_sim_ms_p99, "ms"),
            ("drive_redraw_ms_p50", self.drive_redraw_ms_p50, "ms"),
            ("drive_redraw_ms_p99", self.drive_redraw_ms_p99, "ms"),
            ("drive_cpu_pct_10hz_recording", self.drive_cpu_pct_10hz_recording, "% of a core"),
            ("drive_frames_per_s", self.drive_frames_per_s, "frames/s"),
            ("review_open_50k_ms", self.review_open_50k_ms, "ms"),
            ("review_step_ms_p50", self.review_step_ms_p50, "ms"),
            ("review_step_ms_p99", self.review_step_ms_p99, "ms"),
            ("review_play_4x_fps", self.review_play_4x_fps, "frames/s"),
            ("review_play_4x_dropped", self.review_play_4x_dropped, "frames"),
        ];
        for (k, v, unit) in rows {
            let _ = writeln!(out, "{k:<28} {v:>10.2} {unit}");
        }
        out
    }
}

/// Runs every benchmark (about a minute and a half).
///
/// # Panics
/// If a built-in track fails to parse (a build defect the tests catch).
pub fn run() -> BenchReport {
    let track = Track::builtin("speedway").expect("built-in tracks parse");
    // Poses spread around the lap, drawn in turn so caches see a moving car.
    let poses: Vec<Pose> = (0..64)
        .map(|i| {
            let s = f64::from(i) * track.length() / 64.0;
            let p = track.line.world(TrackPoint { s, d: -3.5 });
            Pose { x: p[0], y: p[1], heading: track.line.heading_at(s) }
        })
        .collect();
    let mut renderer = Renderer::new();
    let _ = track.field();
    let mut rgb = vec![0u8; WIDTH * HEIGHT * 3];
    let specs = CameraId::ALL.map(CameraSpec::dashboard);

    let mut per_camera = Vec::new();
    let started = Instant::now();
    let mut frames = 0usize;
    while started.elapsed().as_secs_f64() < 3.0 {
        for spec in &specs {
            let t = Instant::now();
            renderer.render_into(&track, poses[frames % poses.len()], spec, &mut rgb);
            per_camera.push(t.elapsed().as_secs_f64() * 1e3);
        }
        frames += 1;
    }
    let render_fps_3cam = frames as f64 / started.elapsed().as_secs_f64();

    let mut per_jpeg = Vec::new();
    let started = Instant::now();
    let mut frames = 0usize;
    while started.elapsed().as_secs_f64() < 3.0 {
        for spec in &specs {
            renderer.render_into(&track, poses[frames % poses.len()], spec, &mut rgb);
            let t = Instant::now();
            std::hint::black_box(encode_jpeg(&rgb, WIDTH as u32, HEIGHT as u32));
            per_jpeg.push(t.elapsed().as_secs_f64() * 1e3);
        }
        frames += 1;
    }
    let render_fps_3cam_jpeg = frames as f64 / started.elapsed().as_secs_f64();

    let options = RunOptions {
        track,
        sim: SimConfig { speed_cap_mph: 80.0, ..SimConfig::default() },
        expert: ExpertConfig {
            speed: SpeedMode::Cruise { set_mps: 80.0 * MPS_PER_MPH },
            line: LinePolicy::Diverse,
            ..ExpertConfig::default()
        },
        laps: 1,
        cameras: CameraRequest::CENTER_JPEG,
        pacing: Pacing::Headless,
    };
    let recorder_busy_pct_3cam_10hz = recording::writer_busy_pct_3cam_10hz(&options.track);
    let model = model::run(&options.track);
    renderer.render_into(&options.track, poses[0], &specs[0], &mut rgb);
    let (link_p50, link_p99, link_rate) = link::run(encode_jpeg(&rgb, WIDTH as u32, HEIGHT as u32))
        .unwrap_or((f64::NAN, f64::NAN, f64::NAN));
    let drive = drive::measure(10.0);
    let review = review::measure(&options.track);
    let lap = run_expert(&options, |f, _| {
        std::hint::black_box(f);
        ControlFlow::Continue(())
    });

    BenchReport {
        render_fps_3cam,
        render_fps_3cam_jpeg,
        render_1cam_ms_p50: median(&mut per_camera),
        jpeg_1cam_ms_p50: median(&mut per_jpeg),
        sim_realtime_factor: lap.realtime_factor(),
        recorder_busy_pct_3cam_10hz,
        session_open_50k_ms: recording::session_open_ms(),
        infer_1_ms_p50: model.infer_1_ms_p50,
        infer_1_ms_p99: model.infer_1_ms_p99,
        infer_100_images_per_s: model.infer_100_images_per_s,
        preprocess_images_per_s: model.preprocess_images_per_s,
        train_samples_per_s: model.train_samples_per_s,
        link_roundtrip_ms_p50: link_p50,
        link_roundtrip_ms_p99: link_p99,
        link_messages_per_s: link_rate,
        drive_key_to_sim_ms_p50: drive.map_or(f64::NAN, |d| d.key_to_sim_ms_p50),
        drive_key_to_sim_ms_p99: drive.map_or(f64::NAN, |d| d.key_to_sim_ms_p99),
        drive_redraw_ms_p50: drive.map_or(f64::NAN, |d| d.redraw_ms_p50),
        drive_redraw_ms_p99: drive.map_or(f64::NAN, |d| d.redraw_ms_p99),
        drive_cpu_pct_10hz_recording: drive.map_or(f64::NAN, |d| d.cpu_pct),
        drive_frames_per_s: drive.map_or(f64::NAN, |d| d.frames_per_s),
        review_open_50k_ms: review.map_or(f64::NAN, |r| r.open_ms),
        review_step_ms_p50: review.map_or(f64::NAN, |r| r.step_ms_p50),
        review_step_ms_p99: review.map_or(f64::NAN, |r| r.step_ms_p99),
        review_play_4x_fps: review.map_or(f64::NAN, |r| r.play_4x_fps),
        review_play_4x_dropped: review.map_or(f64::NAN, |r| r.play_4x_dropped),
    }
}

fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}
