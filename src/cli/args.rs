//! The arguments of the headless subcommands (train, serve, connect, sim, record, export,
//! info): clap definitions only; each command's code is in its own module.

use std::path::PathBuf;

use clap::{Args, Subcommand};

/// Which stages `pitwall train` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum StageArg {
    /// Backbone and steering head.
    Steering,
    /// The throttle head on the frozen backbone of --init.
    Throttle,
    /// Steering, then throttle.
    Both,
}

/// `pitwall train`
#[derive(Debug, Args)]
#[expect(clippy::struct_excessive_bools, reason = "clap flags")]
pub struct TrainArgs {
    /// Session folders (pitwall sessions or Udacity folders), read through their edits.
    #[arg(required = true)]
    pub sessions: Vec<PathBuf>,
    /// The model file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// The workspace whose history.jsonl records the run (default: the folder holding the
    /// first session).
    #[arg(long)]
    pub workspace: Option<PathBuf>,
    /// Do not record the run in the history.
    #[arg(long)]
    pub no_history: bool,
    /// Stages to run.
    #[arg(long, value_enum, default_value_t = StageArg::Steering)]
    pub stage: StageArg,
    /// A model to start from (required for --stage throttle).
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// Epochs per stage.
    #[arg(long, default_value_t = 10)]
    pub epochs: u32,
    /// Batch size.
    #[arg(long, default_value_t = 100)]
    pub batch: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = 1e-4)]
    pub lr: f64,
    /// Seed of initialisation, split, shuffling, dropout and augmentation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Steering correction for the side cameras (0 uses the center camera only).
    #[arg(long, default_value_t = 0.2)]
    pub side_correction: f64,
    /// Gaussian smoothing of the labels, sigma in frames.
    #[arg(long)]
    pub smooth: Option<f64>,
    /// Share of 10-second stretches held out for validation: exactly that share of each
    /// session's stretches, evenly spaced through it.
    #[arg(long, default_value_t = 0.2)]
    pub val_fraction: f64,
    /// Train on each session's first N laps only (the frames before its N-th lap was
    /// completed).
    #[arg(long, conflicts_with = "frames")]
    pub laps: Option<u32>,
    /// Train on each session's first N frames only (deleted ones count: the budget is what was
    /// driven).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Also write the final epoch's model to this file (--out keeps the best validation
    /// epoch's).
    #[arg(long)]
    pub last_epoch: Option<PathBuf>,
    /// Turn augmentation off.
    #[arg(long)]
    pub no_augment: bool,
    /// Turn the horizontal flip off.
    #[arg(long)]
    pub no_flip: bool,
    /// Where the run keeps its checkpoint, written after every epoch and removed when the run
    /// completes [default: beside --out, `NAME.checkpoint.safetensors`].
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Go on from the checkpoint of a cancelled or killed run with the same data and settings
    /// (more --epochs train on).
    #[arg(long)]
    pub resume: bool,
    /// The backbone's convolution: pitwall's own, or candle's stock conv2d (about 6x slower;
    /// for comparisons).
    #[arg(long, value_enum, default_value_t = ConvArg::Fast)]
    pub conv: ConvArg,
    /// Print one JSON document at the end.
    #[arg(long)]
    pub json: bool,
    /// Print per-epoch lines even when not on a terminal.
    #[arg(long)]
    pub verbose: bool,
}

/// `pitwall train --conv`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ConvArg {
    /// pitwall's im2col + GEMM op with the bias and ELU fused.
    Fast,
    /// candle's conv2d.
    Stock,
}

/// `pitwall serve`
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// The model that drives.
    #[arg(long)]
    pub model: PathBuf,
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1:4567")]
    pub listen: std::net::SocketAddr,
    /// Set speed of the cruise control for a steering-only model, mph.
    #[arg(long, default_value_t = 20.0)]
    pub set_speed: f64,
    /// Send steer values as JSON numbers (Term 2 sims) instead of strings (Term 1).
    #[arg(long)]
    pub numeric_json: bool,
    /// Stop after answering this many telemetry messages (for scripts and tests).
    #[arg(long)]
    pub max_telemetry: Option<u64>,
    /// Record every frame the sim sends (center camera, as sent) into this new session folder.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// With --record: when the recording is made durable.
    #[command(flatten)]
    pub sync: SyncArgs,
}

/// `pitwall sim connect`
#[derive(Debug, Args)]
pub struct ConnectArgs {
    /// The drive.py-style server to drive against.
    #[arg(long, default_value = "ws://127.0.0.1:4567")]
    pub url: String,
    /// Built-in track name or track file.
    #[arg(long, default_value = "speedway")]
    pub track: String,
    /// Speed cap, mph (the Unity sim's is 30).
    #[arg(long, default_value_t = 30.0)]
    pub max_speed: f64,
    /// Pace the simulation to the wall clock instead of answering as fast as the server does.
    #[arg(long)]
    pub realtime: bool,
    /// Stop after sending this many telemetry messages.
    #[arg(long)]
    pub frames: Option<u64>,
    /// Give up when the server goes away instead of reconnecting.
    #[arg(long)]
    pub no_reconnect: bool,
    /// Print one JSON document at the end.
    #[arg(long)]
    pub json: bool,
}

/// `pitwall sim ...`
#[derive(Debug, Subcommand)]
pub enum SimCommand {
    /// Write the three camera images at a point of a track, for inspection.
    Render(RenderArgs),
    /// Drive laps with the scripted expert or a model.
    Run(RunArgs),
    /// Run the built-in simulator as a Udacity-protocol client of a drive.py-style server.
    Connect(ConnectArgs),
    /// Serve the built-in simulator over the Donkey simulator's protocol (sdsandbox's), so
    /// gym-donkeycar clients and donkeycar's simulator part drive its tracks headless.
    ServeDonkey(ServeDonkeyArgs),
}

/// `pitwall sim serve-donkey`
#[derive(Debug, Args)]
pub struct ServeDonkeyArgs {
    /// Where to listen (the Donkey simulator's port is 9091; give 0.0.0.0:9091 to take
    /// clients from other machines).
    #[arg(long, default_value = "127.0.0.1:9091")]
    pub listen: String,
    /// Telemetry messages per second of simulated time (donkeycar's drive loop runs at 20).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub rate: u32,
    /// Speed cap, mph.
    #[arg(long, default_value_t = 30.0)]
    pub max_speed: f64,
    /// One frame per `control` received, as fast as the client answers, instead of paced to
    /// the wall clock as the real simulator is.
    #[arg(long)]
    pub lockstep: bool,
}

/// `pitwall sim render`
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Built-in track name or track file.
    #[arg(long, default_value = "speedway")]
    pub track: String,
    /// The world the cameras see: a preset (clean, realistic, hard) or a world file; the
    /// track's own `[world]` (clean when it has none) otherwise.
    #[arg(long, value_name = "PRESET|FILE")]
    pub world: Option<String>,
    /// The seed of a randomised world (none: the world's own, or one chosen and recorded).
    #[arg(long)]
    pub world_seed: Option<u64>,
    /// Render as on this lap (a world randomised per lap draws a look for each; 0-based).
    #[arg(long, default_value_t = 0)]
    pub lap: u32,
    /// Render at this time, seconds (the camera's drifts follow it).
    #[arg(long, default_value_t = 0.0)]
    pub time: f64,
    /// Render as driving at this speed along the track's line, mph (the suspension's motion,
    /// the body's roll in turns and the motion blur follow it).
    #[arg(long, default_value_t = 0.0)]
    pub speed: f64,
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

/// The scripted expert's drive, shared by `sim run` and `record`.
#[derive(Debug, Clone, Args)]
#[command(group(clap::ArgGroup::new("pace").required(true).args(["speed", "race"])))]
pub struct ExpertArgs {
    /// Drive with the scripted expert.
    #[arg(long)]
    pub expert: bool,
    /// Built-in track name or track file.
    #[arg(long, default_value = "speedway")]
    pub track: String,
    /// The world the cameras see: a preset (clean, realistic, hard) or a world file; the
    /// track's own `[world]` (clean when it has none) otherwise.
    #[arg(long, value_name = "PRESET|FILE")]
    pub world: Option<String>,
    /// The seed of a randomised world (none: the world's own, or one chosen and recorded).
    #[arg(long)]
    pub world_seed: Option<u64>,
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
    /// Pace the run to the wall clock instead of running as fast as possible.
    #[arg(long)]
    pub realtime: bool,
}

/// `pitwall sim run`
#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("driver").required(true).args(["expert", "model"])))]
pub struct RunArgs {
    /// The drive.
    #[command(flatten)]
    pub drive: ExpertArgs,
    /// Drive with this model instead of the expert (autonomous, from the center camera); a
    /// steering-only model holds --speed with the cruise control.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Cameras rendered each frame.
    #[arg(long, value_enum, default_value_t = CamerasArg::Center)]
    pub cameras: CamerasArg,
    /// Print one JSON document.
    #[arg(long)]
    pub json: bool,
}

/// Which cameras a recording keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RecordCamerasArg {
    /// The center camera only.
    Center,
    /// Center, left and right (for the side-camera steering correction).
    All,
}

/// What `pitwall record` writes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum RecordFormat {
    /// A pitwall session (a Udacity folder with pitwall's sidecars), every camera asked for.
    #[default]
    Session,
    /// A donkeycar tub: the center camera as a donkeycar camera's 160x120 frames.
    Tub,
}

/// `pitwall record`
#[derive(Debug, Clone, Args)]
#[command(group(clap::ArgGroup::new("driver").required(true).args(["expert", "model"])))]
#[expect(clippy::struct_excessive_bools, reason = "clap flags")]
pub struct RecordArgs {
    /// The drive.
    #[command(flatten)]
    pub drive: ExpertArgs,
    /// DAgger: this model drives (from the center camera; a steering-only model holds --speed)
    /// while the scripted expert rides along, labels every frame with its own command, and
    /// takes over when the car strays from its line.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// With --model: the probability that the expert's command is executed on a frame it has
    /// not taken over (DAgger's mixing; 0 lets the model drive).
    #[arg(long, default_value_t = 0.0, requires = "model")]
    pub beta: f64,
    /// With --model: the expert takes over when the car is this far from its line, metres,
    /// or a wheel is beyond an edge line; it hands back once the car is within 0.3 m again.
    #[arg(long, default_value_t = 1.0, requires = "model")]
    pub takeover_offset: f64,
    /// With --model: the expert never takes over (a collision puts the car back on the track).
    #[arg(long, requires = "model")]
    pub no_takeover: bool,
    /// With --model: ride along only over the stretches before the failures of this
    /// evaluation (`pitwall eval --json` of the same model and track), each from the state the
    /// car had 5 s before the failure to --practice-past beyond it, instead of whole laps.
    #[arg(long, value_name = "EVAL.json", requires = "model")]
    pub practice_failures: Option<PathBuf>,
    /// With --practice-failures: metres past each failure that a try drives.
    #[arg(long, default_value_t = crate::sim::practice::STRETCH_PAST_M, requires = "practice_failures")]
    pub practice_past: f64,
    /// With --practice-failures: drive the stretches round and round until this many frames
    /// are recorded (default: each stretch once).
    #[arg(long, requires = "practice_failures")]
    pub practice_frames: Option<u64>,
    /// The session folder to create (or, with --resume, to continue).
    #[arg(long)]
    pub out: PathBuf,
    /// Cameras recorded each frame.
    #[arg(long, value_enum, default_value_t = RecordCamerasArg::All)]
    pub cameras: RecordCamerasArg,
    /// The layout written: a pitwall session, or a donkeycar tub (its center camera only).
    #[arg(long, value_enum, default_value_t, conflicts_with = "resume")]
    pub format: RecordFormat,
    /// Append to the session in --out (one that was interrupted, or finished) instead of
    /// starting a new one.
    #[arg(long)]
    pub resume: bool,
    /// When the recording is made durable.
    #[command(flatten)]
    pub sync: SyncArgs,
    /// The workspace whose history.jsonl records the session (default: the folder holding
    /// --out).
    #[arg(long)]
    pub workspace: Option<PathBuf>,
    /// Do not record the session in the history.
    #[arg(long)]
    pub no_history: bool,
    /// Print one JSON document.
    #[arg(long)]
    pub json: bool,
}

/// `pitwall export`
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The session (a pitwall session or any Udacity `driving_log.csv` folder).
    pub session: PathBuf,
    /// The folder to write; it must not exist or be empty.
    #[arg(long)]
    pub out: PathBuf,
    /// The layout to write: a Udacity folder, or a donkeycar tub (center camera at 160x120).
    #[arg(long, value_enum, default_value_t)]
    pub format: crate::recording::export::ExportFormat,
    /// Print one JSON document.
    #[arg(long)]
    pub json: bool,
}

/// `pitwall info`
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The session (a pitwall session or any Udacity `driving_log.csv` folder).
    pub session: PathBuf,
    /// Print one JSON document.
    #[arg(long)]
    pub json: bool,
}

/// When a recording is made durable: `--sync-every` and `--no-lap-sync`, shared by every command
/// that records.
#[derive(Debug, Clone, Copy, Args)]
pub struct SyncArgs {
    /// Make the recording durable (one filesystem sync) at least this often, in seconds of
    /// driving: what a power cut or a kernel panic can lose. 0 syncs after every frame; `never`
    /// leaves it to the laps and the end of the recording. A killed process loses nothing either
    /// way.
    #[arg(long, value_name = "SECONDS|never", default_value = "1", value_parser = sync_every)]
    pub sync_every: SyncEvery,
    /// Do not also sync on the first frame of every lap.
    #[arg(long)]
    pub no_lap_sync: bool,
}

impl SyncArgs {
    /// The writer's policy.
    pub fn policy(&self) -> crate::recording::SyncPolicy {
        crate::recording::SyncPolicy { every: self.sync_every.0, at_laps: !self.no_lap_sync }
    }
}

impl Default for SyncArgs {
    fn default() -> Self {
        let policy = crate::recording::SyncPolicy::default();
        Self { sync_every: SyncEvery(policy.every), no_lap_sync: !policy.at_laps }
    }
}

/// `--sync-every`: a period, or none.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SyncEvery(pub Option<std::time::Duration>);

fn sync_every(text: &str) -> Result<SyncEvery, String> {
    if text == "never" {
        return Ok(SyncEvery(None));
    }
    match text.parse::<f64>() {
        Ok(s) if s.is_finite() && (0.0..=86_400.0).contains(&s) => {
            Ok(SyncEvery(Some(std::time::Duration::from_secs_f64(s))))
        }
        _ => Err(format!("`{text}` is not a number of seconds from 0 to 86400, or `never`")),
    }
}
