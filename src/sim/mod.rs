//! The built-in simulator: tracks, car dynamics, three rendered cameras, race control and a
//! scripted expert. Nothing here knows about terminals or sockets; links and the TUI sit on top.

pub mod camera;
pub mod car;
pub mod controls;
pub mod encoder;
pub mod expert;
pub mod practice;
pub mod practice_run;
pub mod race;
pub mod rng;
pub mod run;
pub mod simulator;
pub mod snapshot;
pub mod track;
pub mod world;

pub use controls::{CameraImage, Cameras, Controls, Frame, Truth};
pub use simulator::{SimConfig, Simulator};
