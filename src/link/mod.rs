//! Simulator links: every simulator, built-in or external, looks the same to the rest of the
//! program through [`SimLink`]: commands go in, [`LinkEvent`]s come out through a sink.
//!
//! - [`embedded`]: the built-in simulator on its own thread, paced to real time.
//! - [`unity`]: the Unity simulator, which connects to pitwall's Socket.IO server
//!   ([`udacity::server`]); center camera only and no ground truth.
//! - [`udacity`]: the wire protocol, in both roles (server for the Unity sim, client for
//!   drive.py-style servers).
//! - [`donkey`]: the Donkey simulator's protocol, the built-in simulator behind it.
//!
//! The autonomous control path stays inside the link: the link hands each frame to the pilot
//! and applies its decision itself, so a slow redraw never delays the car. The TUI sees a copy.

pub mod donkey;
pub mod embedded;
pub mod external;
pub mod speed_hold;
pub mod udacity;
pub mod unity;

use std::path::PathBuf;

use crate::model::pilot::Decision;
use crate::sim::race::{Incident, LapRecord};
use crate::sim::{Controls, Frame};

/// Who the link takes its commands from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DrivenBy {
    /// The expert's input (keyboard, gamepad) sent with [`LinkCommand::Expert`].
    #[default]
    Expert,
    /// The loaded model, decided inside the link.
    Pilot,
}

/// What the program asks of a simulator.
#[derive(Debug, Clone, PartialEq)]
pub enum LinkCommand {
    /// The expert's current command; `input_t` is when the input behind it arrived (seconds on
    /// the link's clock), to measure input-to-simulator latency.
    Expert {
        /// The command.
        controls: Controls,
        /// When the key or stick event that produced it was read.
        input_t: Option<f64>,
    },
    /// Switch who drives.
    DriveBy(DrivenBy),
    /// Load (or replace) the model; it runs on every frame so its prediction can be shown
    /// even while the expert drives.
    LoadModel(PathBuf),
    /// The model's set speed (steering-only models use cruise control).
    SetSpeed(f64),
    /// The car's speed cap.
    SpeedCap(f64),
    /// While the expert drives, hold this speed (mph) with the link's cruise control in place
    /// of the expert's throttle and brake; `None` gives the pedals back.
    HoldSpeed(Option<f64>),
    /// Freeze or resume the simulation.
    Pause(bool),
    /// Put the car back on the centerline at rest.
    ResetCar,
    /// Render and encode all three cameras (recording) or the center only.
    AllCameras(bool),
    /// Put the car at the stretch's start and, each time it passes the stretch's end or
    /// collides, back there for another try; `None` stops (the car drives on from where it is).
    /// Who drives is set apart, with [`LinkCommand::DriveBy`].
    Practice(Option<crate::sim::practice::Stretch>),
}

/// What a link says about itself.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkInfo {
    /// "built-in speedway", "Unity (127.0.0.1:4567)".
    pub name: String,
    /// Whether frames carry ground truth (pose, laps, edge and collision checks).
    pub truth: bool,
    /// Whether the link can pause and reset the car.
    pub controls_sim: bool,
    /// Cameras it can deliver, for display.
    pub cameras: &'static str,
    /// Whether it can deliver the left and right cameras too.
    pub side_cameras: bool,
    /// Length of a lap, metres, when the simulator knows the track.
    pub lap_length_m: Option<f64>,
    /// The track's plan view, when the simulator knows the track.
    pub map: Option<std::sync::Arc<crate::sim::track::TrackMap>>,
    /// The world its cameras see, when it is pitwall's own and not the plain one.
    pub world: Option<crate::sim::world::World>,
}

impl LinkInfo {
    /// The built-in simulator on `track`: every camera, the ground truth, its map and world.
    pub fn built_in(track: &crate::sim::track::Track) -> Self {
        Self {
            name: format!("built-in {}", track.name),
            truth: true,
            controls_sim: true,
            cameras: "center, left, right",
            side_cameras: true,
            lap_length_m: Some(track.length()),
            map: Some(std::sync::Arc::new(crate::sim::track::TrackMap::of(track))),
            world: (!track.world.is_plain()).then(|| track.world.clone()),
        }
    }

    /// An external simulator that sends its center camera and no ground truth, and that the
    /// link can neither pause nor reset (the Unity and Donkey simulators).
    pub fn camera_only(name: String) -> Self {
        Self {
            name,
            truth: false,
            controls_sim: false,
            cameras: "center only, no ground truth",
            side_cameras: false,
            lap_length_m: None,
            map: None,
            world: None,
        }
    }
}

/// One frame as the link delivers it.
#[derive(Debug, Clone)]
pub struct LinkFrame {
    /// The simulator's frame.
    pub frame: Frame,
    /// The command in effect when the frame was taken.
    pub executed: Controls,
    /// Who drove.
    pub by: DrivenBy,
    /// Laps completed since the previous frame.
    pub laps: Vec<LapRecord>,
    /// Edge excursions and collisions since the previous frame, where they happened (the
    /// built-in simulator's; the Unity sim reports none).
    pub incidents: Vec<Incident>,
    /// Practice tries that ended since the previous frame (the car went back to the start).
    pub practice_tries: Vec<crate::sim::practice::TryEnd>,
    /// The lap in progress, when the simulator knows it.
    pub current_lap: Option<LapRecord>,
    /// Key-to-simulator latency of the expert command that arrived since the previous frame,
    /// seconds (each measurement is reported once).
    pub input_latency_s: Option<f64>,
}

/// What a link reports.
#[derive(Debug, Clone)]
pub enum LinkEvent {
    /// The link is up and says what it is.
    Ready(LinkInfo),
    /// A simulator connected (external simulators).
    Connected(String),
    /// The simulator went away; the link keeps trying.
    Disconnected(String),
    /// A frame.
    Frame(Box<LinkFrame>),
    /// The model decided on a frame (a copy of what the link applied, when it drives).
    Decision {
        /// The frame.
        seq: u64,
        /// The decision.
        decision: Decision,
        /// Frame to decision, seconds.
        latency_s: f64,
    },
    /// A model was loaded; `heads` says whether it has a throttle head.
    ModelLoaded {
        /// The file.
        path: PathBuf,
        /// "steering" or "steering+throttle".
        heads: crate::model::TrainedHeads,
    },
    /// Something failed; the link keeps going.
    Error(String),
}

/// Where a link reports to.
pub type LinkSink = Box<dyn FnMut(LinkEvent) + Send>;

/// A simulator, as the drive screen uses it.
pub trait SimLink: Send {
    /// Sends a command; links never block the caller.
    fn send(&mut self, command: LinkCommand);
}
