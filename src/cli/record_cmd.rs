//! `pitwall record`, `pitwall export` and `pitwall info`: headless work on session folders.

use std::fmt::Write as _;
use std::io::IsTerminal as _;
use std::ops::ControlFlow;

use anyhow::{Context, bail};

use super::sim_cmd::{expert_run, lap_table, require_completed};
use super::{ExportArgs, InfoArgs, RecordArgs, RecordCamerasArg, RecordFormat};
use crate::dagger::intervention_tags;
use crate::recording::Journal;
use crate::recording::stats::{HISTOGRAM_BINS, NEAR_ZERO_STEERING, SessionStats};
use crate::recording::writer::EventSink;
use crate::recording::{
    ControlMode, RecordedFrame, Recorder, RecorderEvent, Session, SessionDriver, SessionInfo,
    export,
};
use crate::sim::car::MPS_PER_MPH;
use crate::sim::expert::SpeedMode;
use crate::sim::run::RunOptions;
use crate::sim::simulator::CameraRequest;

/// What a finished recording did.
pub(super) struct Recorded {
    /// The drive.
    pub(super) report: crate::sim::run::RunReport,
    /// The writer's totals.
    pub(super) status: crate::recording::writer::RecorderStatus,
    /// Takeovers by the expert, on a ride-along.
    pub(super) interventions: Option<u32>,
    /// The tries, on a ride-along over an evaluation's failures.
    pub(super) practice: Option<crate::sim::practice_run::PracticeReport>,
}

pub(super) fn record(args: &RecordArgs) -> anyhow::Result<()> {
    if args.format == RecordFormat::Tub {
        return record_tub(args);
    }
    let Recorded { report, status, interventions, practice } = record_session(args)?;
    if args.json {
        let doc = serde_json::json!({
            "session": args.out,
            "run": report,
            "recording": status,
            "interventions": interventions,
            "practice": practice,
        });
        println!("{doc}");
    } else {
        match &practice {
            Some(p) => println!("{}", super::practice_cmd::summary(p)),
            None => print!("{}", lap_table(&report)?),
        }
        println!(
            "{} frames in {} ({:.1} MB written, writer busy {:.1} s)",
            status.frames,
            args.out.display(),
            status.bytes as f64 / 1e6,
            status.busy_s
        );
        if let Some(n) = interventions {
            println!("{n} interventions by the expert");
        }
    }
    if practice.is_some() { Ok(()) } else { require_completed(&report, args.drive.laps) }
}

/// `record --format tub`: the center camera recorded as a session beside `--out`, then
/// written as a tub there exactly as `export --format tub` writes one, and the session
/// removed; an interrupted run leaves no tub under that name.
fn record_tub(args: &RecordArgs) -> anyhow::Result<()> {
    if args.out.exists() && std::fs::read_dir(&args.out)?.next().is_some() {
        bail!("{} exists and is not empty", args.out.display());
    }
    let name = args.out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let staging = args.out.with_file_name(format!(".{name}.session-{}", std::process::id()));
    let inner = RecordArgs {
        out: staging.clone(),
        cameras: RecordCamerasArg::Center,
        format: RecordFormat::Session,
        no_history: true,
        json: false,
        ..args.clone()
    };
    let recorded = record_session(&inner).and_then(|recorded| {
        let session = Session::open(&staging)?;
        let exported = export::export_as(&session, &args.out, export::ExportFormat::Tub)?;
        Ok((recorded, exported))
    });
    let _ = std::fs::remove_dir_all(&staging);
    let (Recorded { report, .. }, exported) = recorded?;
    if !args.no_history {
        let workspace = super::workspace_of(args.workspace.as_deref(), &args.out);
        crate::eval::history::record_session(&workspace, &args.out).with_context(|| {
            format!("cannot append to {}", workspace.join(crate::eval::history::HISTORY).display())
        })?;
    }
    if args.json {
        println!(
            "{}",
            serde_json::json!({ "tub": args.out, "run": report, "records": exported.frames })
        );
    } else {
        print!("{}", lap_table(&report)?);
        println!("{} records in the tub {}", exported.frames, args.out.display());
    }
    require_completed(&report, args.drive.laps)
}

/// Records the session `args` describe and appends it to the history (unless told not to);
/// prints nothing on stdout. The study's cells record through this too.
pub(super) fn record_session(args: &RecordArgs) -> anyhow::Result<Recorded> {
    let cameras = match args.cameras {
        RecordCamerasArg::Center => CameraRequest::CENTER_JPEG,
        RecordCamerasArg::All => CameraRequest::ALL_JPEG,
    };
    let options = expert_run(&args.drive, cameras)?;
    let stretches = match &args.practice_failures {
        Some(eval) => Some(super::practice_cmd::stretches(eval, &options, args.practice_past)?),
        None => None,
    };
    let recorder = open_recorder(args, &options)?;
    let mut tagged: Vec<(f64, Option<u32>)> = Vec::new();
    let mut practised: Vec<u32> = Vec::new();
    let mut interventions = None;
    let mut practice = None;
    let report = match (&args.model, stretches) {
        (Some(path), Some(stretches)) => {
            let ride = super::practice_cmd::ride(args, path, stretches, &options, &recorder)?;
            (tagged, practised, interventions) =
                (ride.frames, ride.failures, Some(ride.interventions));
            practice = Some(ride.report);
            ride.run
        }
        (None, _) => crate::sim::run::run_expert(&options, |frame, command| {
            let frame = RecordedFrame::from_sim(frame, ControlMode::Manual, command);
            match recorder.submit(frame) {
                Ok(()) => ControlFlow::Continue(()),
                Err(_) => ControlFlow::Break(()),
            }
        }),
        (Some(path), None) => {
            let (mut driver, note) = super::ride_along::dagger_driver(args, path, &options)?;
            let report = crate::sim::run::run(&options, &mut driver, |frame, command| {
                let recorded = super::ride_along::noted_frame(frame, command, &note);
                tagged.push((recorded.t, recorded.intervention));
                match recorder.submit(recorded) {
                    Ok(()) => ControlFlow::Continue(()),
                    Err(_) => ControlFlow::Break(()),
                }
            });
            super::ride_along::report_model_errors(&driver);
            interventions = Some(driver.interventions());
            report
        }
    };
    let status = recorder.finish()?;
    if std::io::stderr().is_terminal() {
        eprintln!();
    }
    if !tagged.is_empty() {
        let base = usize::try_from(status.frames)?.saturating_sub(tagged.len());
        let mut edits = intervention_tags(&tagged, base);
        edits.extend(super::practice_cmd::practice_tags(&practised, base));
        tag_frames(&args.out, edits)?;
    }
    if !args.no_history {
        let workspace = super::workspace_of(args.workspace.as_deref(), &args.out);
        crate::eval::history::record_session(&workspace, &args.out).with_context(|| {
            format!("cannot append to {}", workspace.join(crate::eval::history::HISTORY).display())
        })?;
    }
    Ok(Recorded { report, status, interventions, practice })
}

/// The session writer for `--out`: a new session, or the one there resumed.
fn open_recorder(args: &RecordArgs, options: &RunOptions) -> anyhow::Result<Recorder> {
    if args.resume {
        let session = Session::open(&args.out)?;
        let recorded = session.info.as_ref().and_then(|i| i.track.as_deref());
        if recorded.is_some_and(|t| t != options.track.name) {
            bail!(
                "{} was recorded on {}, not {}",
                args.out.display(),
                recorded.unwrap_or_default(),
                options.track.name
            );
        }
        Ok(Recorder::resume_synced(&args.out, progress_sink(), args.sync.policy())?)
    } else {
        let builtin = SessionInfo::builtin(
            &options.track.name,
            f64::from(options.sim.frame_hz),
            SessionDriver::ExpertScript,
        );
        let info = SessionInfo {
            speed_cap_mph: Some(options.sim.speed_cap_mph),
            set_speed_mph: match options.expert.speed {
                SpeedMode::Cruise { set_mps } => Some(set_mps / MPS_PER_MPH),
                SpeedMode::Race => None,
            },
            model: args.model.as_ref().map(|m| m.display().to_string()),
            seed: Some(args.drive.seed),
            cameras: match args.cameras {
                RecordCamerasArg::Center => vec!["center".into()],
                RecordCamerasArg::All => builtin.cameras.clone(),
            },
            ..builtin.in_world(&options.track.world)
        };
        Ok(Recorder::create_synced(&args.out, &info, progress_sink(), args.sync.policy())?)
    }
}

/// Writes the tags of the frames just recorded into the session's edit journal.
fn tag_frames(
    dir: &std::path::Path,
    edits: Vec<crate::recording::edits::Edit>,
) -> anyhow::Result<()> {
    let mut warnings = Vec::new();
    let mut journal = Journal::load(dir, &mut warnings)?;
    for edit in edits {
        journal.push(edit)?;
    }
    Ok(())
}

/// Progress on a terminal's stderr every 50 frames; nothing when piped.
fn progress_sink() -> EventSink {
    let tty = std::io::stderr().is_terminal();
    Box::new(move |event| match event {
        RecorderEvent::Progress(s) if tty && s.frames % 50 == 0 => {
            eprint!("\r{} frames, {:.1} MB", s.frames, s.bytes as f64 / 1e6);
        }
        RecorderEvent::Failed(message) => eprintln!("\npitwall: {message}"),
        _ => {}
    })
}

pub(super) fn export(args: &ExportArgs) -> anyhow::Result<()> {
    let session = Session::open(&args.session)?;
    let report = export::export_as(&session, &args.out, args.format)
        .with_context(|| format!("exporting {}", args.session.display()))?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "wrote {} frames to {} (edit revision {}; left out: {} deleted, {} with missing \
             images)",
            report.frames,
            report.out.display(),
            report.revision,
            report.deleted,
            report.missing_images
        );
    }
    Ok(())
}

pub(super) fn info(args: &InfoArgs) -> anyhow::Result<()> {
    let session = Session::open(&args.session)?;
    let stats = SessionStats::of(&session);
    if args.json {
        println!("{}", serde_json::to_string(&stats)?);
    } else {
        print!("{}", info_text(&stats)?);
    }
    Ok(())
}

fn info_text(s: &SessionStats) -> anyhow::Result<String> {
    let mut out = String::new();
    writeln!(out, "session    {}", s.dir)?;
    if let Some(sim) = &s.simulator {
        writeln!(
            out,
            "simulator  {sim}{}",
            s.track.as_ref().map(|t| format!(", track {t}")).unwrap_or_default()
        )?;
    }
    let rate = s.rate_hz.map_or_else(|| "-".into(), |r| format!("{r:.1} Hz"));
    writeln!(
        out,
        "frames     {} ({} kept, {} deleted, {} relabelled), {:.1} s at {rate} (times from {})",
        s.frames,
        s.kept_frames,
        s.deleted_frames,
        s.relabelled_frames,
        s.duration_s,
        match s.times {
            crate::recording::TimeSource::Sidecar => "frames.csv".to_owned(),
            crate::recording::TimeSource::FileNames => "image names".to_owned(),
            crate::recording::TimeSource::RecordStamps => "the records' timestamps".to_owned(),
            crate::recording::TimeSource::Assumed { rate_hz } => format!("an assumed {rate_hz} Hz"),
        }
    )?;
    if let Some(laps) = s.laps_driven {
        writeln!(out, "laps       {laps} driven")?;
    }
    writeln!(
        out,
        "cameras    center {}, left {}, right {}; {} rows with missing images",
        s.cameras.center, s.cameras.left, s.cameras.right, s.missing_images
    )?;
    if let Some(c) = s.control {
        writeln!(
            out,
            "control    manual {}, autonomous {}, intervention {}, dagger {}",
            c.manual, c.autonomous, c.intervention, c.dagger
        )?;
    }
    writeln!(
        out,
        "steering   mean {:+.3}, std {:.3}, range {:+.2}..{:+.2}, |s| < {NEAR_ZERO_STEERING}: {:.1}%",
        s.steering.mean,
        s.steering.std,
        s.steering.min,
        s.steering.max,
        s.steering.near_zero_share * 100.0
    )?;
    let peak = s.steering.histogram.iter().copied().max().unwrap_or(0).max(1);
    for (i, count) in s.steering.histogram.iter().enumerate() {
        let lo = -1.0 + 2.0 * i as f64 / HISTOGRAM_BINS as f64;
        let bar = "#".repeat((count * 40).div_ceil(peak));
        writeln!(out, "  {lo:+.1} {count:>7} {bar}")?;
    }
    writeln!(out, "throttle   mean {:.3}, std {:.3}", s.throttle.mean, s.throttle.std)?;
    writeln!(
        out,
        "edits      revision {}{}",
        s.edit_revision,
        if s.in_progress { "; the recording is open or was interrupted (resumable)" } else { "" }
    )?;
    for w in &s.warnings {
        writeln!(out, "warning    {w}")?;
    }
    Ok(out)
}
