//! The terminal screens: `pitwall drive` (and `pitwall` with no arguments) and `pitwall review`.

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::bail;
use clap::Args;

use crate::tui::widgets::camera::Graphics;
use crate::tui::{DriveOptions, SimChoice};

/// `pitwall drive`
#[derive(Debug, Clone, Args)]
pub struct DriveArgs {
    /// Which simulator: the built-in one, the Unity sim (which connects to --listen), or the
    /// Donkey sim (which pitwall connects to at --connect).
    #[arg(long, value_enum, default_value_t = SimChoice::Builtin)]
    pub sim: SimChoice,
    /// Track of the built-in simulator: a name from `pitwall tracks` or a track file.
    #[arg(long, default_value = "speedway")]
    pub track: String,
    /// The world the cameras see: a preset (clean, realistic, hard) or a world file; the
    /// track's own `[world]` (clean when it has none) otherwise.
    #[arg(long, value_name = "PRESET|FILE")]
    pub world: Option<String>,
    /// Where the Unity simulator connects (its autonomous mode dials 127.0.0.1:4567).
    #[arg(long, default_value = "127.0.0.1:4567")]
    pub listen: SocketAddr,
    /// Where the Donkey simulator listens (its port is 9091).
    #[arg(long, default_value = "127.0.0.1:9091")]
    pub connect: String,
    /// The Donkey simulator's scene to load (default: the first it lists).
    #[arg(long)]
    pub scene: Option<String>,
    /// A model to load: it drives in autonomous mode, and shows its prediction meanwhile.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Speed cap, mph.
    #[arg(long, default_value_t = 30.0)]
    pub max_speed: f64,
    /// The model's set speed (cruise control for steering-only models), mph.
    #[arg(long, default_value_t = 25.0)]
    pub set_speed: f64,
    /// Where recordings go: one folder per session.
    #[arg(long, default_value = "recordings")]
    pub workspace: PathBuf,
    /// A keymap preset (default, wasd, xbox, playstation) or a keymap file to overlay.
    #[arg(long)]
    pub keymap: Option<String>,
    /// How the camera image is drawn.
    #[arg(long, value_enum, default_value_t = Graphics::Auto)]
    pub graphics: Graphics,
    /// When recordings are made durable.
    #[command(flatten)]
    pub sync: super::args::SyncArgs,
}

impl Default for DriveArgs {
    fn default() -> Self {
        Self {
            sim: SimChoice::Builtin,
            track: "speedway".into(),
            world: None,
            listen: SocketAddr::from(([127, 0, 0, 1], 4567)),
            connect: "127.0.0.1:9091".into(),
            scene: None,
            model: None,
            max_speed: 30.0,
            set_speed: 25.0,
            workspace: PathBuf::from("recordings"),
            keymap: None,
            graphics: Graphics::Auto,
            sync: super::args::SyncArgs::default(),
        }
    }
}

pub(super) fn drive(args: &DriveArgs) -> anyhow::Result<()> {
    for (name, mph) in [("--max-speed", args.max_speed), ("--set-speed", args.set_speed)] {
        if !(mph > 0.0 && mph <= 150.0) {
            bail!("{name} {mph} is out of range (0 to 150 mph)");
        }
    }
    // A model that cannot load refuses to start, as a bad keymap or track does, rather than
    // opening a screen whose one line about it scrolls away.
    if let Some(model) = &args.model {
        crate::model::Model::load(model).map_err(|e| anyhow::anyhow!("--model: {e}"))?;
    }
    crate::tui::run(&DriveOptions {
        sim: args.sim,
        track: args.track.clone(),
        world: args.world.as_deref().map(crate::sim::world::World::choose).transpose()?,
        listen: args.listen,
        connect: args.connect.clone(),
        scene: args.scene.clone(),
        model: args.model.clone(),
        max_speed_mph: args.max_speed,
        set_speed_mph: args.set_speed,
        workspace: args.workspace.clone(),
        keymap: args.keymap.clone(),
        graphics: args.graphics,
        sync: args.sync.policy(),
    })
}

/// `pitwall review`
#[derive(Debug, Clone, Args)]
pub struct ReviewArgs {
    /// The session folder (a pitwall session or any Udacity recording).
    pub session: PathBuf,
    /// A model whose steering predictions to plot beside the labels.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// A keymap preset or file (its `[review]` section).
    #[arg(long)]
    pub keymap: Option<String>,
}

pub(super) fn review(args: &ReviewArgs) -> anyhow::Result<()> {
    crate::tui::session::run_review(&crate::tui::session::ReviewOptions {
        session: args.session.clone(),
        model: args.model.clone(),
        keymap: args.keymap.clone(),
    })
}
