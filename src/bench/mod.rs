//! `pitwall bench`: throughput of this machine, measured in this process, under stable keys
//! (the README's "Benchmarks" names each; each capability adds its own as it lands).

pub mod conv;
mod donkey;
mod drive;
mod eval;
mod link;
mod model;
mod recording;
mod review;
pub mod soak;
mod soak_control;
pub mod unity_link;
mod world;

use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::sync::Arc;
use std::time::Instant;

use clap::ValueEnum as _;

use crate::sim::camera::{CameraId, CameraSpec, HEIGHT, Pose, Renderer, WIDTH, encode_jpeg};
use crate::sim::car::MPS_PER_MPH;
use crate::sim::expert::{ExpertConfig, LinePolicy, SpeedMode};
use crate::sim::run::{Pacing, RunOptions, run_expert};
use crate::sim::simulator::{CameraRequest, SimConfig};
use crate::sim::track::{Track, TrackPoint};

/// The parts of `pitwall bench`, each run on its own with `--only`; all of them run in the
/// order declared here.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
pub enum BenchPart {
    /// The renderer and the JPEG encoder.
    Render,
    /// A headless expert lap.
    Sim,
    /// The session writer and opening a large session.
    Recording,
    /// Inference, preprocessing and training.
    Model,
    /// The Udacity link: pitwall's own client, and a client writing as the Unity sim does.
    Link,
    /// The drive screen's loop.
    Drive,
    /// The review screen's loop.
    Review,
    /// Evaluation and sweeps with a model trained for the purpose (about two minutes).
    Eval,
    /// The world's features, one at a time, and the `realistic` world's lap and cameras.
    World,
}

/// How much work each part does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Effort {
    /// As the README's numbers were measured.
    Full,
    /// About a tenth of each part's time, samples and sizes (`--quick`): every key is taken, so
    /// the run checks that each part works, but the numbers are too noisy to quote and the
    /// sizes in some keys' names (`_50k`) are not the sizes used.
    Quick,
}

impl Effort {
    /// Seconds to spend where the full run spends `full`.
    fn seconds(self, full: f64) -> f64 {
        match self {
            Self::Full => full,
            Self::Quick => full / 10.0,
        }
    }

    /// How many of something to time where the full run times `full` (at least 10).
    fn count(self, full: usize) -> usize {
        match self {
            Self::Full => full,
            Self::Quick => (full / 10).max(10),
        }
    }
}

/// Measured numbers; rates per second, times in milliseconds. A number is `None` (JSON `null`)
/// when its part was not asked for, or could not be measured (the run says why on stderr).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct BenchReport {
    /// Three-camera frames rendered per second (raw RGB).
    pub render_fps_3cam: Option<f64>,
    /// Three-camera frames rendered and JPEG-encoded per second.
    pub render_fps_3cam_jpeg: Option<f64>,
    /// Median time to render one camera.
    pub render_1cam_ms_p50: Option<f64>,
    /// Median time to JPEG-encode one camera image.
    pub jpeg_1cam_ms_p50: Option<f64>,
    /// Simulated seconds per wall second: headless expert lap, speedway, 80 mph, center camera
    /// rendered and encoded every frame.
    pub sim_realtime_factor: Option<f64>,
    /// Percent of one core the session writer is busy recording three cameras at 10 Hz.
    pub recorder_busy_pct_3cam_10hz: Option<f64>,
    /// The same with no sync until the recording closes: the difference is what the default
    /// sync policy costs.
    pub recorder_busy_pct_3cam_10hz_unsynced: Option<f64>,
    /// Median time to open a 50,000-frame session (index only).
    pub session_open_50k_ms: Option<f64>,
    /// Median PilotNet forward time for one frame.
    pub infer_1_ms_p50: Option<f64>,
    /// 99th percentile PilotNet forward time for one frame.
    pub infer_1_ms_p99: Option<f64>,
    /// Median PilotNet forward time for one frame on a thread of rayon's pool.
    pub infer_1_pool_ms_p50: Option<f64>,
    /// PilotNet forward images per second at batch 100.
    pub infer_100_images_per_s: Option<f64>,
    /// JPEG frames to network input per second, one thread.
    pub preprocess_images_per_s: Option<f64>,
    /// Training samples per second (batch 100, Adam, full steps).
    pub train_samples_per_s: Option<f64>,
    /// Median Udacity-link round trip over loopback (telemetry out, steer back), trivial policy.
    pub link_roundtrip_ms_p50: Option<f64>,
    /// 99th percentile of the same.
    pub link_roundtrip_ms_p99: Option<f64>,
    /// Telemetry messages per second one request chain sustains.
    pub link_messages_per_s: Option<f64>,
    /// Median round trip of a client writing as the Unity simulator does (Nagle on, 1016-byte
    /// fragments, one write each) to `pitwall serve` with a model answering.
    pub link_unity_roundtrip_ms_p50: Option<f64>,
    /// 99th percentile of the same.
    pub link_unity_roundtrip_ms_p99: Option<f64>,
    /// Median round trip of the Donkey link over loopback: a simulator's telemetry (a real
    /// 160x120 JPEG) out, pitwall's `control` back.
    pub link_donkey_roundtrip_ms_p50: Option<f64>,
    /// 99th percentile of the same.
    pub link_donkey_roundtrip_ms_p99: Option<f64>,
    /// Drive screen: key event to its command entering the simulator thread's channel, median.
    pub drive_key_to_sim_ms_p50: Option<f64>,
    /// The same, 99th percentile.
    pub drive_key_to_sim_ms_p99: Option<f64>,
    /// Drive screen: the loop's hand-over of one screen (the state's snapshot given to the
    /// painter thread), median: the longest a key waits behind a screen.
    pub drive_handover_ms_p50: Option<f64>,
    /// The same, 99th percentile.
    pub drive_handover_ms_p99: Option<f64>,
    /// Drive screen: one full redraw at 80x24 on the painter's thread (into a buffer), median.
    pub drive_redraw_ms_p50: Option<f64>,
    /// The same, 99th percentile.
    pub drive_redraw_ms_p99: Option<f64>,
    /// Drive screen: the painter's write of one screen to a test terminal, median.
    pub drive_paint_ms_p50: Option<f64>,
    /// The same, 99th percentile.
    pub drive_paint_ms_p99: Option<f64>,
    /// Percent of one core the whole process uses while driving at 10 Hz with recording on.
    pub drive_cpu_pct_10hz_recording: Option<f64>,
    /// Frames per second the drive screen received meanwhile (the target is 10).
    pub drive_frames_per_s: Option<f64>,
    /// Review: open a 50,000-frame three-camera session (index, effective view, marks).
    pub review_open_50k_ms: Option<f64>,
    /// Review: open a 50,000-record donkeycar tub (index, effective view, marks).
    pub review_open_tub_50k_ms: Option<f64>,
    /// Review: one frame step, key to the new frame's image drawn, median.
    pub review_step_ms_p50: Option<f64>,
    /// The same, 99th percentile.
    pub review_step_ms_p99: Option<f64>,
    /// Review: frames drawn with their image per second at 4x (every frame is 40).
    pub review_play_4x_fps: Option<f64>,
    /// Review: frames the 4x playhead passed without drawing them with their image.
    pub review_play_4x_dropped: Option<f64>,
    /// Simulated seconds per wall second of `pitwall eval` (speedway, 40 mph, center camera, a
    /// trained model at 10 Hz).
    pub eval_realtime_factor: Option<f64>,
    /// Wall seconds of a six-speed sweep (30 to 80 mph, two laps each), speeds side by side.
    pub sweep_6_speeds_s: Option<f64>,
    /// The same sweep one speed after the other (`eval --jobs 1`).
    pub sweep_6_speeds_serial_s: Option<f64>,
    /// Median time to render the center camera with the sun and its shadows on.
    pub render_1cam_ms_p50_sun: Option<f64>,
    /// The same with rain (a wet road, puddles, drops on the lens).
    pub render_1cam_ms_p50_rain: Option<f64>,
    /// The same with the road's wear and worn lines.
    pub render_1cam_ms_p50_wear: Option<f64>,
    /// The same with the camera's faults (exposure, white balance, noise, vignette, bounce).
    pub render_1cam_ms_p50_camera: Option<f64>,
    /// The same with the verge's variety (mowing stripes, dry patches, ruts).
    pub render_1cam_ms_p50_verge: Option<f64>,
    /// The same with the body's roll and motion blur at speed.
    pub render_1cam_ms_p50_motion: Option<f64>,
    /// The same in the `realistic` world.
    pub render_1cam_ms_p50_realistic: Option<f64>,
    /// The same in the `hard` world.
    pub render_1cam_ms_p50_hard: Option<f64>,
    /// Three-camera frames rendered per second in the `realistic` world.
    pub render_fps_3cam_realistic: Option<f64>,
    /// `sim_realtime_factor` in the `realistic` world.
    pub sim_realtime_factor_realistic: Option<f64>,
}

impl BenchReport {
    /// A human-readable table; numbers not measured show as `-`.
    pub fn table(&self) -> String {
        let mut out = String::new();
        let rows = [
            ("render_fps_3cam", self.render_fps_3cam, "frames/s"),
            ("render_fps_3cam_jpeg", self.render_fps_3cam_jpeg, "frames/s"),
            ("render_1cam_ms_p50", self.render_1cam_ms_p50, "ms"),
            ("jpeg_1cam_ms_p50", self.jpeg_1cam_ms_p50, "ms"),
            ("sim_realtime_factor", self.sim_realtime_factor, "x"),
            ("recorder_busy_pct_3cam_10hz", self.recorder_busy_pct_3cam_10hz, "% of a core"),
            (
                "recorder_busy_pct_3cam_10hz_unsynced",
                self.recorder_busy_pct_3cam_10hz_unsynced,
                "% of a core",
            ),
            ("session_open_50k_ms", self.session_open_50k_ms, "ms"),
            ("infer_1_ms_p50", self.infer_1_ms_p50, "ms"),
            ("infer_1_ms_p99", self.infer_1_ms_p99, "ms"),
            ("infer_1_pool_ms_p50", self.infer_1_pool_ms_p50, "ms"),
            ("infer_100_images_per_s", self.infer_100_images_per_s, "images/s"),
            ("preprocess_images_per_s", self.preprocess_images_per_s, "images/s"),
            ("train_samples_per_s", self.train_samples_per_s, "samples/s"),
            ("link_roundtrip_ms_p50", self.link_roundtrip_ms_p50, "ms"),
            ("link_roundtrip_ms_p99", self.link_roundtrip_ms_p99, "ms"),
            ("link_messages_per_s", self.link_messages_per_s, "messages/s"),
            ("link_unity_roundtrip_ms_p50", self.link_unity_roundtrip_ms_p50, "ms"),
            ("link_unity_roundtrip_ms_p99", self.link_unity_roundtrip_ms_p99, "ms"),
            ("link_donkey_roundtrip_ms_p50", self.link_donkey_roundtrip_ms_p50, "ms"),
            ("link_donkey_roundtrip_ms_p99", self.link_donkey_roundtrip_ms_p99, "ms"),
            ("drive_key_to_sim_ms_p50", self.drive_key_to_sim_ms_p50, "ms"),
            ("drive_key_to_sim_ms_p99", self.drive_key_to_sim_ms_p99, "ms"),
            ("drive_handover_ms_p50", self.drive_handover_ms_p50, "ms"),
            ("drive_handover_ms_p99", self.drive_handover_ms_p99, "ms"),
            ("drive_redraw_ms_p50", self.drive_redraw_ms_p50, "ms"),
            ("drive_redraw_ms_p99", self.drive_redraw_ms_p99, "ms"),
            ("drive_paint_ms_p50", self.drive_paint_ms_p50, "ms"),
            ("drive_paint_ms_p99", self.drive_paint_ms_p99, "ms"),
            ("drive_cpu_pct_10hz_recording", self.drive_cpu_pct_10hz_recording, "% of a core"),
            ("drive_frames_per_s", self.drive_frames_per_s, "frames/s"),
            ("review_open_50k_ms", self.review_open_50k_ms, "ms"),
            ("review_open_tub_50k_ms", self.review_open_tub_50k_ms, "ms"),
            ("review_step_ms_p50", self.review_step_ms_p50, "ms"),
            ("review_step_ms_p99", self.review_step_ms_p99, "ms"),
            ("review_play_4x_fps", self.review_play_4x_fps, "frames/s"),
            ("review_play_4x_dropped", self.review_play_4x_dropped, "frames"),
            ("eval_realtime_factor", self.eval_realtime_factor, "x"),
            ("sweep_6_speeds_s", self.sweep_6_speeds_s, "s"),
            ("sweep_6_speeds_serial_s", self.sweep_6_speeds_serial_s, "s"),
            ("render_1cam_ms_p50_sun", self.render_1cam_ms_p50_sun, "ms"),
            ("render_1cam_ms_p50_rain", self.render_1cam_ms_p50_rain, "ms"),
            ("render_1cam_ms_p50_wear", self.render_1cam_ms_p50_wear, "ms"),
            ("render_1cam_ms_p50_camera", self.render_1cam_ms_p50_camera, "ms"),
            ("render_1cam_ms_p50_verge", self.render_1cam_ms_p50_verge, "ms"),
            ("render_1cam_ms_p50_motion", self.render_1cam_ms_p50_motion, "ms"),
            ("render_1cam_ms_p50_realistic", self.render_1cam_ms_p50_realistic, "ms"),
            ("render_1cam_ms_p50_hard", self.render_1cam_ms_p50_hard, "ms"),
            ("render_fps_3cam_realistic", self.render_fps_3cam_realistic, "frames/s"),
            ("sim_realtime_factor_realistic", self.sim_realtime_factor_realistic, "x"),
        ];
        for (k, v, unit) in rows {
            let _ = match v {
                Some(v) => writeln!(out, "{k:<36} {v:>10.2} {unit}"),
                None => writeln!(out, "{k:<36} {:>10} {unit}", "-"),
            };
        }
        out
    }
}

/// A number that could not be taken: says so on stderr, and leaves it out.
fn measured(what: &str, value: f64) -> Option<f64> {
    if value.is_finite() {
        Some(value)
    } else {
        eprintln!("pitwall bench: {what} could not be measured");
        None
    }
}

/// Runs the parts asked for, or every part when `parts` is empty (about four minutes at
/// [`Effort::Full`]).
///
/// # Panics
/// If a built-in track fails to parse (a build defect the tests catch).
pub fn run(parts: &[BenchPart], effort: Effort) -> BenchReport {
    let track = Track::builtin("speedway").expect("built-in tracks parse");
    let mut report = BenchReport::default();
    let asked = |p: &BenchPart| parts.is_empty() || parts.contains(p);
    for part in BenchPart::value_variants().iter().copied().filter(asked) {
        match part {
            BenchPart::Render => render(&track, effort, &mut report),
            BenchPart::Sim => {
                let lap = run_expert(&expert_lap(&track), |f, _| {
                    std::hint::black_box(f);
                    ControlFlow::Continue(())
                });
                report.sim_realtime_factor = measured("sim_realtime_factor", lap.realtime_factor());
            }
            BenchPart::Recording => {
                let synced = crate::recording::SyncPolicy::default();
                let busy = recording::writer_busy_pct_3cam_10hz(&track, effort, synced);
                report.recorder_busy_pct_3cam_10hz = measured("recorder_busy_pct_3cam_10hz", busy);
                let unsynced = crate::recording::SyncPolicy { every: None, at_laps: false };
                let busy = recording::writer_busy_pct_3cam_10hz(&track, effort, unsynced);
                report.recorder_busy_pct_3cam_10hz_unsynced =
                    measured("recorder_busy_pct_3cam_10hz_unsynced", busy);
                report.session_open_50k_ms =
                    measured("session_open_50k_ms", recording::session_open_ms(effort));
            }
            BenchPart::Model => {
                let m = model::run(&track, effort);
                report.infer_1_ms_p50 = measured("infer_1_ms_p50", m.infer_1_ms_p50);
                report.infer_1_ms_p99 = measured("infer_1_ms_p99", m.infer_1_ms_p99);
                report.infer_1_pool_ms_p50 = measured("infer_1_pool_ms_p50", m.infer_1_pool_ms_p50);
                report.infer_100_images_per_s =
                    measured("infer_100_images_per_s", m.infer_100_images_per_s);
                report.preprocess_images_per_s =
                    measured("preprocess_images_per_s", m.preprocess_images_per_s);
                report.train_samples_per_s = measured("train_samples_per_s", m.train_samples_per_s);
            }
            BenchPart::Link => link_parts(&track, effort, &mut report),
            BenchPart::Drive => match drive::measure(effort.seconds(10.0)) {
                Some(d) => {
                    report.drive_key_to_sim_ms_p50 = Some(d.key_to_sim_ms_p50);
                    report.drive_key_to_sim_ms_p99 = Some(d.key_to_sim_ms_p99);
                    report.drive_handover_ms_p50 =
                        measured("drive_handover_ms_p50", d.handover_ms_p50);
                    report.drive_handover_ms_p99 =
                        measured("drive_handover_ms_p99", d.handover_ms_p99);
                    report.drive_redraw_ms_p50 = measured("drive_redraw_ms_p50", d.redraw_ms_p50);
                    report.drive_redraw_ms_p99 = measured("drive_redraw_ms_p99", d.redraw_ms_p99);
                    report.drive_paint_ms_p50 = measured("drive_paint_ms_p50", d.paint_ms_p50);
                    report.drive_paint_ms_p99 = measured("drive_paint_ms_p99", d.paint_ms_p99);
                    report.drive_cpu_pct_10hz_recording =
                        measured("drive_cpu_pct_10hz_recording", d.cpu_pct);
                    report.drive_frames_per_s = Some(d.frames_per_s);
                }
                None => {
                    eprintln!("pitwall bench: the drive screen's loop failed; drive_* left out");
                }
            },
            BenchPart::Review => {
                donkey::review_tub(&track, effort, &mut report);
                match review::measure(&track, effort) {
                    Some(r) => {
                        report.review_open_50k_ms = Some(r.open_ms);
                        report.review_step_ms_p50 = Some(r.step_ms_p50);
                        report.review_step_ms_p99 = Some(r.step_ms_p99);
                        report.review_play_4x_fps = Some(r.play_4x_fps);
                        report.review_play_4x_dropped = Some(r.play_4x_dropped);
                    }
                    None => eprintln!(
                        "pitwall bench: the review session could not be made; review_* left out"
                    ),
                }
            }
            BenchPart::Eval => {
                match with_own_binary("eval", |exe, dir| eval::measure(exe, dir, effort)) {
                    Ok(e) => {
                        report.eval_realtime_factor = Some(e.realtime_factor);
                        report.sweep_6_speeds_s = Some(e.sweep_s);
                        report.sweep_6_speeds_serial_s = Some(e.sweep_serial_s);
                    }
                    Err(e) => eprintln!("pitwall bench: eval_* and sweep_* left out: {e:#}"),
                }
            }
            BenchPart::World => world::run(&track, effort, &mut report),
        }
    }
    report
}

/// Poses spread around the lap, drawn in turn so caches see a moving car.
fn lap_poses(track: &Track) -> Vec<Pose> {
    (0..64)
        .map(|i| {
            let s = f64::from(i) * track.length() / 64.0;
            let p = track.line.world(TrackPoint { s, d: -3.5 });
            Pose { x: p[0], y: p[1], heading: track.line.heading_at(s) }
        })
        .collect()
}

fn render(track: &Track, effort: Effort, report: &mut BenchReport) {
    let poses = lap_poses(track);
    let mut renderer = Renderer::new();
    let _ = track.field();
    let mut rgb = vec![0u8; WIDTH * HEIGHT * 3];
    let specs = CameraId::ALL.map(CameraSpec::dashboard);

    let mut per_camera = Vec::new();
    let started = Instant::now();
    let mut frames = 0usize;
    while started.elapsed().as_secs_f64() < effort.seconds(3.0) {
        for spec in &specs {
            let t = Instant::now();
            renderer.render_into(track, poses[frames % poses.len()], spec, &mut rgb);
            per_camera.push(t.elapsed().as_secs_f64() * 1e3);
        }
        frames += 1;
    }
    report.render_fps_3cam = Some(frames as f64 / started.elapsed().as_secs_f64());

    let mut per_jpeg = Vec::new();
    let started = Instant::now();
    let mut frames = 0usize;
    while started.elapsed().as_secs_f64() < effort.seconds(3.0) {
        for spec in &specs {
            renderer.render_into(track, poses[frames % poses.len()], spec, &mut rgb);
            let t = Instant::now();
            std::hint::black_box(encode_jpeg(&rgb, WIDTH as u32, HEIGHT as u32));
            per_jpeg.push(t.elapsed().as_secs_f64() * 1e3);
        }
        frames += 1;
    }
    report.render_fps_3cam_jpeg = Some(frames as f64 / started.elapsed().as_secs_f64());
    report.render_1cam_ms_p50 = Some(median(&mut per_camera));
    report.jpeg_1cam_ms_p50 = Some(median(&mut per_jpeg));
}

/// The headless expert lap `sim_realtime_factor` times.
fn expert_lap(track: &Arc<Track>) -> RunOptions {
    RunOptions {
        track: track.clone(),
        sim: SimConfig { speed_cap_mph: 80.0, ..SimConfig::default() },
        expert: ExpertConfig {
            speed: SpeedMode::Cruise { set_mps: 80.0 * MPS_PER_MPH },
            line: LinePolicy::Diverse,
            ..ExpertConfig::default()
        },
        laps: 1,
        cameras: CameraRequest::CENTER_JPEG,
        pacing: Pacing::Headless,
    }
}

fn link_parts(track: &Track, effort: Effort, report: &mut BenchReport) {
    let mut renderer = Renderer::new();
    let mut rgb = vec![0u8; WIDTH * HEIGHT * 3];
    renderer.render_into(
        track,
        lap_poses(track)[0],
        &CameraSpec::dashboard(CameraId::Center),
        &mut rgb,
    );
    let jpeg = encode_jpeg(&rgb, WIDTH as u32, HEIGHT as u32);
    match link::run(jpeg.clone(), effort.count(1000)) {
        Some((p50, p99, rate)) => {
            report.link_roundtrip_ms_p50 = Some(p50);
            report.link_roundtrip_ms_p99 = Some(p99);
            report.link_messages_per_s = Some(rate);
        }
        None => eprintln!("pitwall bench: the loopback link failed; link_roundtrip_* left out"),
    }
    match with_own_binary("unity", |exe, dir| {
        unity_link::measure(exe, dir, &jpeg, effort.count(200))
    }) {
        Ok(r) => {
            report.link_unity_roundtrip_ms_p50 = Some(r.p50_ms);
            report.link_unity_roundtrip_ms_p99 = Some(r.p99_ms);
        }
        Err(e) => eprintln!("pitwall bench: link_unity_roundtrip_* left out: {e:#}"),
    }
    donkey::link_parts(&jpeg, effort, report);
}

/// Runs `measure` with this binary (the parts that run `pitwall serve`, `record` and `train`
/// as a user does) and a scratch folder, removed afterwards.
fn with_own_binary<T>(
    what: &str,
    measure: impl FnOnce(&std::path::Path, &std::path::Path) -> anyhow::Result<T>,
) -> anyhow::Result<T> {
    let scratch = recording::Scratch::new(what);
    let exe = std::env::current_exe()?;
    std::fs::create_dir_all(&scratch.0)?;
    measure(&exe, &scratch.0)
}

/// The value at quantile `q` (0.5: the median) of `values`, which it sorts; `NaN` when empty.
/// User plus system clock ticks of a process from its `/proc/PID/stat` line: the 14th and 15th
/// fields, counted after the name's closing parenthesis (a name may hold spaces).
fn process_cpu_ticks(stat: &str) -> Option<u64> {
    let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    Some(fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?)
}

fn percentile(values: &mut [f64], q: f64) -> f64 {
    values.sort_by(f64::total_cmp);
    values.get(((values.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(f64::NAN)
}

fn median(values: &mut [f64]) -> f64 {
    percentile(values, 0.5)
}
