//! A moment of a run kept to go back to: the car's pose, speed and wheel angle, and where on
//! the lap it was, and the trail of them a run keeps. Practice restores one; incidents carry the
//! one a few seconds before them.

use std::collections::VecDeque;

use super::car::{CarState, MPS_PER_MPH};

/// Seconds before a failure that practice starts from, unless told otherwise (to the frame:
/// the state is the frame taken at, or up to a frame before, that moment).
pub const PRACTICE_LEAD_S: f64 = 5.0;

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

/// The snapshots of the last `lead_s` seconds, oldest first.
#[derive(Debug, Clone)]
pub struct Trail {
    lead_s: f64,
    snapshots: VecDeque<CarSnapshot>,
}

impl Trail {
    /// A trail that keeps `lead_s` seconds.
    pub fn new(lead_s: f64) -> Self {
        Self { lead_s: lead_s.max(0.0), snapshots: VecDeque::new() }
    }

    /// Adds the newest snapshot and forgets those more than `lead_s` older.
    pub fn push(&mut self, snapshot: CarSnapshot) {
        // A hair of slack so that a snapshot exactly `lead_s` old stays despite rounding.
        let oldest = snapshot.t_s - self.lead_s - 1e-9;
        while self.snapshots.front().is_some_and(|s| s.t_s < oldest) {
            self.snapshots.pop_front();
        }
        self.snapshots.push_back(snapshot);
    }

    /// Forgets everything (the car was moved: what came before does not lead here).
    pub fn clear(&mut self) {
        self.snapshots.clear();
    }

    /// The state `lead_s` before the newest snapshot, or the oldest kept when the run (or the
    /// time since the car was last moved) is shorter.
    pub fn lead(&self) -> Option<CarSnapshot> {
        self.snapshots.front().copied()
    }
}
