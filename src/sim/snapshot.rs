//! A moment of a run kept to go back to: the car's pose, speed and wheel angle, and where on
//! the lap it was. Practice restores one; incidents carry the one a few seconds before them.

use super::car::{CarState, MPS_PER_MPH};

/// Where the car was and what it was doing at one moment: enough to put it back exactly there.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CarSnapshot {
    /// Simulation time, seconds.
    pub t_s: f64,
    /// World position of the car's centre, metres.
    pub x_m: f64,
    /// World position of the car's centre, metres.
    pub y_m: f64,
    /// Heading, radians counterclockwise from +x.
    pub heading_rad: f64,
    /// Forward speed, m/s.
    pub speed_mps: f64,
    /// Wheel angle, radians, positive right.
    pub steer_rad: f64,
    /// Distance along the lap, metres.
    pub s_m: f64,
}

impl CarSnapshot {
    /// The speed in mph.
    pub fn speed_mph(&self) -> f64 {
        self.speed_mps / MPS_PER_MPH
    }

    /// The car state this snapshot restores: throttle and sliding start afresh, as they do
    /// after any step.
    pub fn car_state(&self) -> CarState {
        CarState {
            x: self.x_m,
            y: self.y_m,
            heading: self.heading_rad,
            speed: self.speed_mps,
            steer: self.steer_rad,
            throttle: 0.0,
            sliding: false,
        }
    }
}
