//! `pitwall eval` (the 5-lap protocol and speed sweeps, headless) and `pitwall history`.

use std::fmt::Write as _;
use std::io::IsTerminal as _;
use std::path::PathBuf;

use anyhow::{Context as _, bail};
use clap::Args;

use crate::eval::history;
use crate::eval::{EvalConfig, EvalReport, evaluate, sweep};

/// `pitwall eval`
#[derive(Debug, Clone, Args)]
pub struct EvalArgs {
    /// The model file.
    #[arg(long)]
    pub model: PathBuf,
    /// Track: a name from `pitwall tracks` or a track file.
    #[arg(long, default_value = "speedway")]
    pub track: String,
    /// The world to evaluate in (to test generalisation: another than the one trained in): a preset (clean, realistic, hard) or a world file; the
    /// track's own `[world]` (clean when it has none) otherwise.
    #[arg(long, value_name = "PRESET|FILE")]
    pub world: Option<String>,
    /// The seed of a randomised world (none: the world's own, or one chosen and recorded).
    #[arg(long)]
    pub world_seed: Option<u64>,
    /// Laps to drive (the method's protocol is 5).
    #[arg(long, default_value_t = 5)]
    pub laps: u32,
    /// Set speed of the cruise control, mph (required for steering-only models; a two-head
    /// model without it drives on its own throttle under --max-speed).
    #[arg(long)]
    pub set_speed: Option<f64>,
    /// Speed cap, mph (defaults to the set speed, or 120 on the model's own throttle).
    #[arg(long)]
    pub max_speed: Option<f64>,
    /// Max stable speed: run the protocol at each of these set speeds (for example
    /// 30,40,50,60,70,80) and report the highest that passes.
    #[arg(long, value_delimiter = ',')]
    pub sweep: Vec<f64>,
    /// With --sweep: speeds run at a time, sharing the cores (default: one per core; 1 runs
    /// them one after the other). The rows are the same either way.
    #[arg(long, requires = "sweep", value_parser = clap::value_parser!(u32).range(1..))]
    pub jobs: Option<u32>,
    /// The workspace whose history.jsonl records the result.
    #[arg(long, default_value = "recordings")]
    pub workspace: PathBuf,
    /// Do not record the result in the history.
    #[arg(long)]
    pub no_history: bool,
    /// Print one JSON document.
    #[arg(long)]
    pub json: bool,
}

/// `pitwall history`
#[derive(Debug, Clone, Args)]
pub struct HistoryArgs {
    /// The workspace.
    #[arg(long, default_value = "recordings")]
    pub workspace: PathBuf,
    /// Print JSON: the iterations table and every entry.
    #[arg(long)]
    pub json: bool,
    /// Also draw max stable speed and ALT against training data into this file (.svg or .png).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

fn check_speed(name: &str, mph: f64) -> anyhow::Result<()> {
    if mph > 0.0 && mph <= 150.0 {
        Ok(())
    } else {
        bail!("{name} {mph} is out of range (0 to 150 mph)")
    }
}

fn row(r: &EvalReport) -> String {
    let speed = r
        .set_speed_mph
        .map_or_else(|| format!("own <{:.0}", r.speed_cap_mph), |s| format!("{s:.0}"));
    format!(
        "{speed:>8} {:>5} {:>9} {:>6} {:>8.1} {:>8.1}  {}",
        if r.verdict.pass { "pass" } else { "FAIL" },
        r.alt_s.map_or_else(|| "-".into(), |a| format!("{a:.2}")),
        r.edge_excursions,
        r.edge_time_s,
        r.max_speed_mph,
        r.verdict.reason
    )
}

const HEADER: &str = "     mph  pass   ALT s  edges   edge s  max mph  verdict";

pub(super) fn eval(args: &EvalArgs) -> anyhow::Result<()> {
    let track = super::sim_cmd::track_in(&args.track, args.world.as_deref(), args.world_seed)?;
    for &s in args.set_speed.iter().chain(&args.max_speed).chain(&args.sweep) {
        check_speed("speed", s)?;
    }
    if args.laps == 0 {
        bail!("--laps must be at least 1");
    }
    let config = EvalConfig {
        track,
        laps: args.laps,
        set_speed_mph: args.set_speed,
        speed_cap_mph: args.max_speed.or(args.set_speed).unwrap_or(120.0),
    };
    let tty = std::io::stderr().is_terminal() && !args.json;
    if !args.json && !config.track.world.is_plain() {
        println!("world: {}", config.track.world.describe());
    }
    let record = |r: &EvalReport| -> anyhow::Result<()> {
        if !args.no_history {
            history::record_eval(&args.workspace, r).with_context(|| {
                format!("cannot append to {}", args.workspace.join(history::HISTORY).display())
            })?;
        }
        Ok(())
    };
    if args.sweep.is_empty() {
        let report = evaluate(&args.model, &config)?;
        record(&report)?;
        if args.json {
            println!("{}", serde_json::to_string(&report)?);
        } else {
            println!("{HEADER}\n{}", row(&report));
            for i in &report.incidents {
                println!("  lap {}: {} at {:.0} m ({})", i.lap, i.kind.name(), i.s_m, i.segment);
            }
        }
        return if report.verdict.pass {
            Ok(())
        } else {
            bail!("the model failed the protocol: {}", report.verdict.reason)
        };
    }
    if tty {
        eprintln!("{HEADER}");
    }
    let mut failed_record = None;
    let jobs = args.jobs.map_or_else(crate::threads::cores, |j| j as usize);
    let report = sweep(&args.model, &config, &args.sweep, jobs, |r| {
        if tty {
            eprintln!("{}", row(r));
        }
        if let Err(e) = record(r) {
            failed_record.get_or_insert(e);
        }
    })?;
    if let Some(e) = failed_record {
        return Err(e);
    }
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        if !tty {
            println!("{HEADER}");
            for r in &report.rows {
                println!("{}", row(r));
            }
        }
        match report.max_stable_speed_mph {
            Some(s) => println!("max stable speed: {s:.0} mph"),
            None => println!("max stable speed: none (no speed passed)"),
        }
    }
    Ok(())
}

pub(super) fn show_history(args: &HistoryArgs) -> anyhow::Result<()> {
    let (entries, warnings) = history::read(&args.workspace);
    for w in &warnings {
        eprintln!("pitwall: {w}");
    }
    let table = history::iterations(&entries);
    if let Some(path) = &args.plot {
        crate::plot::write(&crate::eval::plot::figures(&table), path)?;
    }
    if args.json {
        let segments = history::failing_segments(&entries);
        println!(
            "{}",
            serde_json::json!({ "iterations": table, "segments": segments, "entries": entries })
        );
        return Ok(());
    }
    if table.is_empty() {
        println!(
            "no models in {} yet (pitwall train and pitwall eval record them)",
            args.workspace.join(history::HISTORY).display()
        );
        return Ok(());
    }
    let mut out = String::new();
    writeln!(
        out,
        "{:>4} {:>5} {:>8} {:>8} {:>9} {:>8} {:>5} {:>4} {:>5}  model",
        "iter", "laps", "sessions", "frames", "max mph", "ALT s", "edge", "pass", "runs"
    )?;
    for i in &table {
        writeln!(
            out,
            "{:>4} {:>5} {:>8} {:>8} {:>9} {:>8} {:>5} {:>4} {:>5}  {}",
            i.iteration,
            i.laps.map_or_else(|| "-".into(), |l| l.to_string()),
            i.sessions,
            i.frames,
            i.max_stable_speed_mph.map_or_else(|| "-".into(), |s| format!("{s:.0}")),
            i.alt_s.map_or_else(|| "-".into(), |a| format!("{a:.2}")),
            i.edge_check.map_or("-", |e| if e { "clean" } else { "over" }),
            if i.evaluations == 0 {
                "-"
            } else if i.pass {
                "yes"
            } else {
                "no"
            },
            i.evaluations,
            i.model
        )?;
    }
    let failing = history::failing_segments(&entries);
    if !failing.is_empty() {
        writeln!(out, "\nwhere the evaluations went wrong, most often first:")?;
        for f in failing.iter().take(10) {
            writeln!(
                out,
                "  {} {}: {} collisions, {} edge excursions, in {} of the runs",
                f.track, f.segment, f.collisions, f.edge_excursions, f.runs
            )?;
        }
    }
    print!("{out}");
    Ok(())
}
