//! `pitwall tracks`, `pitwall sim render` and `pitwall sim run`.

use std::fmt::Write as _;
use std::io::Write as _;

use anyhow::{Context, bail};

use super::{CamerasArg, ExpertArgs, LineArg, RenderArgs, RunArgs};
use std::sync::Arc;

use crate::sim::camera::{CameraId, HEIGHT, Moment, Pose, Renderer, WIDTH};
use crate::sim::car::MPS_PER_MPH;
use crate::sim::expert::{ExpertConfig, LinePolicy, SpeedMode};
use crate::sim::run::{Pacing, RunOptions, RunReport, run_expert};
use crate::sim::simulator::{CameraRequest, SimConfig};
use crate::sim::track::{Track, TrackPoint};
use crate::sim::world::World;

/// One row of `pitwall tracks`.
#[derive(Debug, serde::Serialize)]
struct TrackRow {
    name: String,
    length_miles: f64,
    length_m: f64,
    turns: usize,
    description: String,
}

pub(super) fn tracks(json: bool) -> anyhow::Result<()> {
    let mut rows = Vec::new();
    for name in Track::builtin_names() {
        let t = Track::builtin(name)?;
        rows.push(TrackRow {
            name: t.name.clone(),
            length_miles: t.length_miles(),
            length_m: t.length(),
            turns: t.turns().len(),
            description: t.description.clone(),
        });
    }
    if json {
        println!("{}", serde_json::to_string(&rows)?);
        return Ok(());
    }
    let mut out = format!("{:<10} {:>8} {:>6}  {}\n", "track", "miles", "turns", "description");
    for r in &rows {
        writeln!(out, "{:<10} {:>8.2} {:>6}  {}", r.name, r.length_miles, r.turns, r.description)?;
    }
    print!("{out}");
    Ok(())
}

/// `--track` in `--world` (the track's own world without one), seeded for the session it
/// may record.
pub(super) fn track_in(
    track: &str,
    world: Option<&str>,
    seed: Option<u64>,
) -> anyhow::Result<Arc<Track>> {
    let world = world.map(World::choose).transpose()?;
    let chosen = crate::recording::clock::session_seed;
    Ok(Track::resolve_for_session(track, world.as_ref(), seed, chosen)?)
}

pub(super) fn render(args: &RenderArgs) -> anyhow::Result<()> {
    let track = track_in(&args.track, args.world.as_deref(), args.world_seed)?;
    if !args.time.is_finite() || args.time < 0.0 {
        bail!("--time must be 0 seconds or more");
    }
    if !args.speed.is_finite() || !(0.0..=200.0).contains(&args.speed) {
        bail!("--speed must be between 0 and 200 mph");
    }
    if !args.at.is_finite() || args.at < 0.0 {
        bail!("--at must be a distance in metres, 0 or more (the lap is {:.0} m)", track.length());
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let s = track.line.wrap_s(args.at);
    let p = track.line.world(TrackPoint { s, d: args.offset });
    let pose = Pose { x: p[0], y: p[1], heading: track.line.heading_at(s) + args.yaw.to_radians() };
    let mut renderer = Renderer::new();
    let speed_mps = args.speed * crate::sim::car::MPS_PER_MPH;
    let moment = Moment {
        t_s: args.time,
        speed_mps,
        lap: args.lap,
        // Following the line: the sideways acceleration of its curve at this speed.
        lateral_mps2: speed_mps * speed_mps * track.line.curvature_at(s),
    };
    for id in CameraId::ALL {
        let image = renderer.render_at(&track, pose, moment, id, true);
        let rgb = &image.rgb;
        let jpg = args.out.join(format!("{}.jpg", id.name()));
        std::fs::write(&jpg, image.jpeg.as_deref().unwrap_or_default())
            .with_context(|| format!("cannot write {}", jpg.display()))?;
        if args.png {
            let png = args.out.join(format!("{}.png", id.name()));
            image::save_buffer(
                &png,
                rgb,
                WIDTH as u32,
                HEIGHT as u32,
                image::ExtendedColorType::Rgb8,
            )
            .with_context(|| format!("cannot write {}", png.display()))?;
        }
    }
    println!(
        "wrote center, left and right at {s:.1} m of {} ({}) to {}",
        track.name,
        track.world.describe(),
        args.out.display()
    );
    Ok(())
}

/// The run that `args` describe, with `cameras` rendered.
pub(super) fn expert_run(args: &ExpertArgs, cameras: CameraRequest) -> anyhow::Result<RunOptions> {
    let track = track_in(&args.track, args.world.as_deref(), args.world_seed)?;
    if args.laps == 0 {
        bail!("--laps must be at least 1");
    }
    let speed = match (args.speed, args.race) {
        (Some(mph), false) if mph.is_finite() && mph > 0.0 && mph <= 150.0 => {
            SpeedMode::Cruise { set_mps: mph * MPS_PER_MPH }
        }
        (Some(mph), false) => bail!("--speed {mph} is out of range (0 to 150 mph)"),
        _ => SpeedMode::Race,
    };
    let cap = args.max_speed.unwrap_or(match speed {
        SpeedMode::Cruise { set_mps } => set_mps / MPS_PER_MPH,
        SpeedMode::Race => 120.0,
    });
    if !(1.0..=150.0).contains(&cap) {
        bail!("--max-speed {cap} is out of range (1 to 150 mph)");
    }
    let line = match args.line {
        LineArg::Diverse => LinePolicy::Diverse,
        LineArg::Center => LinePolicy::Center,
        LineArg::Left => LinePolicy::Lane(0),
        LineArg::Right => LinePolicy::Lane(track.lanes - 1),
    };
    Ok(RunOptions {
        track,
        sim: SimConfig { speed_cap_mph: cap, ..SimConfig::default() },
        expert: ExpertConfig { speed, line, seed: args.seed, ..ExpertConfig::default() },
        laps: args.laps,
        cameras,
        pacing: if args.realtime { Pacing::RealTime } else { Pacing::Headless },
    })
}

pub(super) fn run(args: &RunArgs) -> anyhow::Result<()> {
    let cameras = match args.cameras {
        CamerasArg::None => CameraRequest::NONE,
        CamerasArg::Center => CameraRequest::CENTER_JPEG,
        CamerasArg::All => CameraRequest::ALL_JPEG,
    };
    let options = expert_run(&args.drive, cameras)?;
    let report = match &args.model {
        Some(model) => super::model_cmd::drive(model, &args.drive, options)?,
        None => run_expert(&options, |_, _| std::ops::ControlFlow::Continue(())),
    };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        std::io::stdout().write_all(lap_table(&report)?.as_bytes())?;
    }
    require_completed(&report, args.drive.laps)
}

/// Fails a run that stopped before its laps were done.
pub(super) fn require_completed(report: &RunReport, laps: u32) -> anyhow::Result<()> {
    if !report.completed {
        bail!(
            "the driver completed only {} of {laps} laps before the time limit (or was stopped)",
            report.laps.len()
        );
    }
    Ok(())
}

/// The per-lap table and a summary line.
pub(super) fn lap_table(report: &RunReport) -> anyhow::Result<String> {
    let mut out = String::new();
    writeln!(
        out,
        "{:>4} {:>9} {:>6} {:>8} {:>10} {:>8}",
        "lap", "time s", "edges", "edge s", "collisions", "max mph"
    )?;
    for (i, l) in report.laps.iter().enumerate() {
        writeln!(
            out,
            "{:>4} {:>9.2} {:>6} {:>8.1} {:>10} {:>8.1}",
            i + 1,
            l.time_s,
            l.edge_excursions,
            l.edge_time_s,
            l.collisions,
            l.max_speed_mph
        )?;
    }
    writeln!(
        out,
        "{} frames, {:.0} s simulated in {:.2} s ({:.0}x real time)",
        report.frames,
        report.sim_s,
        report.wall_s,
        report.realtime_factor()
    )?;
    Ok(out)
}
