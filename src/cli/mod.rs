//! The command line: clap definitions and the dispatch of each subcommand.
//!
//! Headless commands print a short human summary, or with `--json` one JSON document on stdout,
//! and fail with a one-line reason and a non-zero exit status.

mod sim_cmd;

use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

/// pitwall: train end-to-end driving networks with an expert in the loop.
#[derive(Debug, Parser)]
#[command(name = "pitwall", version, about, arg_required_else_help = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// List the built-in tracks with their lengths and turn counts.
    Tracks {
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// The built-in simulator, headless.
    #[command(subcommand)]
    Sim(SimCommand),
    /// Measure renderer and simulator throughput on this machine.
    Bench {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
}

/// `pitwall sim ...`
#[derive(Debug, Subcommand)]
pub enum SimCommand {
    /// Write the three camera images at a point of a track, for inspection.
    Render(RenderArgs),
    /// Drive laps with the scripted expert.
    Run(RunArgs),
}

/// `pitwall sim render`
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Built-in track name or track file.
    #[arg(long, default_value = "speedway")]
    pub track: String,
    /// Distance along the centerline from the start/finish line, metres.
    #[arg(long, default_value_t = 0.0)]
    pub at: f64,
    /// Lateral offset from the centerline, metres (positive: left).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub offset: f64,
    /// Heading relative to the track direction, degrees (positive: left).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub yaw: f64,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: std::path::PathBuf,
    /// Also write lossless PNG copies beside the JPEGs.
    #[arg(long)]
    pub png: bool,
}

/// Where the expert drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LineArg {
    /// Lanes, lane changes and edge runs at random (the method's data guidelines).
    Diverse,
    /// The centerline.
    Center,
    /// The left lane.
    Left,
    /// The right lane.
    Right,
}

/// Which cameras to render per frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CamerasArg {
    /// None (telemetry only).
    None,
    /// The center camera, JPEG-encoded.
    Center,
    /// All three, JPEG-encoded.
    All,
}

/// `pitwall sim run`
#[derive(Debug, Args)]
#[expect(clippy::struct_excessive_bools, reason = "clap flags")]
#[command(group(clap::ArgGroup::new("pace").required(true).args(["speed", "race"])))]
pub struct RunArgs {
    /// Drive with the scripted expert (the only driver of headless runs for now).
    #[arg(long, required = true)]
    pub expert: bool,
    /// Built-in track name or track file.
    #[arg(long, default_value = "speedway")]
    pub track: String,
    /// Laps to drive.
    #[arg(long, default_value_t = 1)]
    pub laps: u32,
    /// Constant set speed (cruise control), mph.
    #[arg(long)]
    pub speed: Option<f64>,
    /// Race mode: full throttle on straights, brake for the turns.
    #[arg(long)]
    pub race: bool,
    /// Speed cap, mph (default: the set speed, or 120 in race mode).
    #[arg(long)]
    pub max_speed: Option<f64>,
    /// Seed of the expert's manoeuvres.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Where the expert drives.
    #[arg(long, value_enum, default_value_t = LineArg::Diverse)]
    pub line: LineArg,
    /// Cameras rendered each frame.
    #[arg(long, value_enum, default_value_t = CamerasArg::Center)]
    pub cameras: CamerasArg,
    /// Pace the run to the wall clock instead of running as fast as possible.
    #[arg(long)]
    pub realtime: bool,
    /// Print one JSON document.
    #[arg(long)]
    pub json: bool,
}

/// Parses the command line and runs it; errors become one line on stderr and exit status 1.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pitwall: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Runs a parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Tracks { json } => sim_cmd::tracks(json),
        Command::Sim(SimCommand::Render(args)) => sim_cmd::render(&args),
        Command::Sim(SimCommand::Run(args)) => sim_cmd::run(&args),
        Command::Bench { json } => {
            let report = crate::bench::run();
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                print!("{}", report.table());
            }
            Ok(())
        }
    }
}
