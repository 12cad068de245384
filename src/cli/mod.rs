//! The command line: clap definitions and the dispatch of each subcommand.
//!
//! Headless commands print a short human summary, or with `--json` one JSON document on stdout,
//! and fail with a one-line reason and a non-zero exit status.

mod args;
mod drive_cmd;
mod eval_cmd;
mod link_cmd;
mod model_cmd;
mod practice_cmd;
mod record_cmd;
mod ride_along;
mod sim_cmd;
mod study_cell;
mod study_cmd;
mod study_run;
mod study_steps;
mod train_cmd;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

pub use args::{
    CamerasArg, ConnectArgs, ConvArg, ExpertArgs, ExportArgs, InfoArgs, LineArg, RecordArgs,
    RecordCamerasArg, RecordFormat, RenderArgs, RunArgs, ServeArgs, SimCommand, StageArg,
    TrainArgs,
};
pub use drive_cmd::{DriveArgs, ReviewArgs};

/// pitwall: train end-to-end driving networks with an expert in the loop.
#[derive(Debug, Parser)]
#[command(name = "pitwall", version, about, args_conflicts_with_subcommands = true)]
pub struct Cli {
    /// What to do; without one, the drive screen (`pitwall --track technical` is
    /// `pitwall drive --track technical`).
    #[command(subcommand)]
    pub command: Option<Command>,
    /// The drive screen's options, when no subcommand is given.
    #[command(flatten)]
    pub drive: DriveArgs,
    /// Threads for the network's kernels and the sweeps (default: every core this process may
    /// use), for fair comparisons and shared machines; also read from `PITWALL_THREADS`.
    #[arg(long, global = true, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// The drive screen (the default): drive by keyboard or gamepad, toggle the model, record.
    Drive(DriveArgs),
    /// Scrub through a session: trim, delete, relabel and overdub frames, undo; the recording
    /// itself is never rewritten (edits go to its journal).
    Review(ReviewArgs),
    /// List the built-in tracks with their lengths and turn counts.
    Tracks {
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// The built-in simulator, headless.
    #[command(subcommand)]
    Sim(SimCommand),
    /// Record laps of the scripted expert into a new session folder, headless.
    Record(RecordArgs),
    /// Write the effective view of a session (edits applied) as a plain Udacity folder.
    Export(ExportArgs),
    /// Summarise a session: frames, laps, rate, cameras, missing images, labels, edits.
    Info(InfoArgs),
    /// Drive the Unity simulator autonomously with a model: a drive.py drop-in that listens for
    /// the sim (it connects to 127.0.0.1:4567 in autonomous mode).
    Serve(ServeArgs),
    /// The 5-lap evaluation protocol on the built-in simulator (or a max-stable-speed sweep),
    /// recorded in the workspace history.
    Eval(eval_cmd::EvalArgs),
    /// The workspace history: evaluations per model, max stable speed, ALT, edge check.
    History(eval_cmd::HistoryArgs),
    /// Train a model on sessions: steering first, then a throttle head on the frozen backbone.
    Train(TrainArgs),
    /// The method's experiment: record, train and sweep every condition of a study file (or a
    /// preset: table3, table4, table4-realistic, insight2, dagger), resumable, on every core or a Slurm cluster, and
    /// report the tables beside the method's.
    Study(study_cmd::StudyArgs),
    /// Model files: inspect one, or write a new untrained one.
    #[command(subcommand)]
    Model(ModelCommand),
    /// Measure renderer, simulator, recording and model throughput on this machine.
    Bench {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Only the convolution: each backbone layer, forward and backward, pitwall's op
        /// against candle's stock conv2d, and the whole network with each.
        #[arg(long)]
        conv: bool,
        /// With --conv: leave candle's stock convolution out (most of the run's minute).
        #[arg(long, requires = "conv")]
        no_stock: bool,
        /// With --conv: only the whole network, no per-layer table (a few seconds with
        /// --no-stock: short enough to alternate with the PyTorch reference's `train` mode).
        #[arg(long, requires = "conv")]
        net_only: bool,
        /// Only these parts (comma-separated); the others print as `-` (JSON `null`).
        #[arg(long, value_delimiter = ',', conflicts_with = "conv")]
        only: Vec<crate::bench::BenchPart>,
        /// Instead, drive the drive screen's loop this many seconds (at least 60: recording
        /// three cameras, a model driving, takeovers) and report memory, dropped frames and
        /// the latencies minute by minute.
        #[arg(long, value_name = "SECONDS", conflicts_with_all = ["conv", "only"])]
        soak: Option<f64>,
        /// Every part at about a tenth of its time and sizes (a minute or two): checks that
        /// every part runs and every key is measured; the numbers are too noisy to quote.
        #[arg(long, conflicts_with_all = ["conv", "soak"])]
        quick: bool,
    },
}

/// `pitwall model ...`
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Print what a model file says about itself: input, crop, trained heads, training data.
    Info {
        /// The model file.
        file: PathBuf,
        /// Print the metadata as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Write an untrained PilotNet with seeded weights (a starting point, or for testing links).
    Init {
        /// The file to write.
        #[arg(long)]
        out: PathBuf,
        /// Seed of the initial weights.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
}

/// Parses the command line and runs it; errors become one line on stderr and exit status 1.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(n) = cli.threads {
        crate::threads::set_process_threads(n as usize);
    }
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pitwall: {}", crate::errors::one_line(&e));
            ExitCode::FAILURE
        }
    }
}

/// The workspace a command records into: the one given, or the folder holding `path`.
fn workspace_of(given: Option<&std::path::Path>, path: &std::path::Path) -> PathBuf {
    given.map_or_else(
        || match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
            _ => PathBuf::from("."),
        },
        std::path::Path::to_owned,
    )
}

/// Runs a parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command.unwrap_or(Command::Drive(cli.drive)) {
        Command::Drive(args) => drive_cmd::drive(&args),
        Command::Review(args) => drive_cmd::review(&args),
        Command::Eval(args) => eval_cmd::eval(&args),
        Command::History(args) => eval_cmd::show_history(&args),
        Command::Tracks { json } => sim_cmd::tracks(json),
        Command::Sim(SimCommand::Render(args)) => sim_cmd::render(&args),
        Command::Sim(SimCommand::Run(args)) => sim_cmd::run(&args),
        Command::Sim(SimCommand::Connect(args)) => link_cmd::connect(&args),
        Command::Sim(SimCommand::ServeDonkey(args)) => link_cmd::serve_donkey(&args),
        Command::Serve(args) => link_cmd::serve(&args),
        Command::Train(args) => train_cmd::train(&args),
        Command::Study(args) => study_cmd::study(&args),
        Command::Record(args) => record_cmd::record(&args),
        Command::Export(args) => record_cmd::export(&args),
        Command::Info(args) => record_cmd::info(&args),
        Command::Model(ModelCommand::Info { file, json }) => model_cmd::info(&file, json),
        Command::Model(ModelCommand::Init { out, seed }) => model_cmd::init(&out, seed),
        Command::Bench { json, conv: true, no_stock, net_only, .. } => {
            let report = crate::bench::conv::run(!no_stock, !net_only)?;
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                print!("{}", report.table());
            }
            Ok(())
        }
        Command::Bench { json, soak: Some(seconds), .. } => {
            let report = crate::bench::soak::run(seconds)?;
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                print!("{}", report.table());
            }
            Ok(())
        }
        Command::Bench { json, conv: false, only, soak: None, quick, .. } => {
            let effort =
                if quick { crate::bench::Effort::Quick } else { crate::bench::Effort::Full };
            let report = crate::bench::run(&only, effort);
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                print!("{}", report.table());
            }
            Ok(())
        }
    }
}
