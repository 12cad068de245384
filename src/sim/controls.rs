//! What goes into a simulator ([`Controls`]) and what comes out of it ([`Frame`]), shared by the
//! built-in simulator and, later, every simulator link.

use std::sync::Arc;

/// Driver inputs, as every simulator takes them.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Controls {
    /// `-1` full left .. `1` full right lock (plus or minus 25 degrees at the wheels).
    pub steering: f64,
    /// `0..1`.
    pub throttle: f64,
    /// `0..1`.
    pub brake: f64,
}

impl Controls {
    /// Clamps every field into its range (and maps NaN to zero), so no input can upset physics.
    pub fn clamped(self) -> Self {
        let fix = |v: f64, lo: f64| if v.is_nan() { 0.0 } else { v.clamp(lo, 1.0) };
        Self {
            steering: fix(self.steering, -1.0),
            throttle: fix(self.throttle, 0.0),
            brake: fix(self.brake, 0.0),
        }
    }
}

/// One camera image: raw RGB for in-process consumers, and JPEG when it was encoded.
#[derive(Debug, Clone)]
pub struct CameraImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major RGB8.
    pub rgb: Arc<[u8]>,
    /// JPEG bytes (quality about 75), when requested.
    pub jpeg: Option<Arc<[u8]>>,
    /// The quality the image is recorded at: `jpeg`'s, or, when it was not encoded, the quality
    /// the built-in simulator's world would encode it at, so that a model can see it exactly as
    /// recorded ([`crate::model::recorded`]).
    pub jpeg_quality: u8,
}

/// The three dashboard cameras; each is optional (the Udacity sim sends only the center).
#[derive(Debug, Clone, Default)]
pub struct Cameras {
    /// Center camera.
    pub center: Option<CameraImage>,
    /// Left camera.
    pub left: Option<CameraImage>,
    /// Right camera.
    pub right: Option<CameraImage>,
}

/// Ground truth that only the built-in simulator knows.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Truth {
    /// World position of the car's centre.
    pub x: f64,
    /// World position of the car's centre.
    pub y: f64,
    /// Heading, radians counterclockwise from +x.
    pub heading: f64,
    /// Distance along the lap.
    pub s: f64,
    /// Laps completed.
    pub lap: u32,
    /// Time into the current lap.
    pub lap_time_s: f64,
    /// Fraction of the current lap covered, `0..1`.
    pub lap_progress: f64,
    /// Lateral offset from the centerline (positive left).
    pub lateral_offset_m: f64,
    /// A wheel is beyond an edge line now.
    pub off_edge: bool,
    /// A collision happened since the previous frame.
    pub collision: bool,
    /// The tyres are at the grip limit (the car slides wide).
    pub sliding: bool,
}

/// What a simulator delivers at each frame (10 Hz by default).
#[derive(Debug, Clone)]
pub struct Frame {
    /// Simulation time.
    pub t: f64,
    /// Frame number from 0.
    pub seq: u64,
    /// Camera images.
    pub cameras: Cameras,
    /// Speed.
    pub speed_mph: f64,
    /// Steering angle at the wheels, degrees, positive right.
    pub steering_deg: f64,
    /// Throttle being executed.
    pub throttle: f64,
    /// Built-in simulator only.
    pub truth: Option<Truth>,
}
