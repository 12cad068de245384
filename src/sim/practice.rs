//! Practice from a failure: the car's state a few seconds before every edge excursion and
//! collision, kept as a run goes, and the stretch the car drives again from there.
//!
//! The state comes from the run's recorded truth rather than from replaying it: a model driving
//! live answers frames as fast as its thread allows, so a replay would not meet the same states.
//! A [`Trail`] holds the snapshots of the last [`SimConfig::practice_lead_s`] seconds, one per
//! frame, and every [`Incident`] carries the oldest of them. [`Practice`] follows one stretch:
//! from that state to a set distance past the failure, then back to its start for another try.
//!
//! [`SimConfig::practice_lead_s`]: super::SimConfig::practice_lead_s
//! [`Incident`]: super::race::Incident

use super::race::{Incident, RaceEvents};
use super::simulator::Simulator;
pub use super::snapshot::{CarSnapshot, PRACTICE_LEAD_S, Trail};

/// Metres past a failure that a practice try drives before it starts again.
pub const STRETCH_PAST_M: f64 = 50.0;

/// An incident with the number it is known by: 1 for the first of a run or a drive, in order.
/// Practice frames are tagged `practice-N` with it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Failure {
    /// Its number.
    pub id: u32,
    /// What happened, where, and the state before it.
    pub incident: Incident,
}

/// The tag of frames recorded practising failure `id`.
pub fn practice_tag(id: u32) -> String {
    format!("practice-{id}")
}

/// One stretch to practise: from the state before a failure to `past_m` beyond it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stretch {
    /// The failure.
    pub failure: Failure,
    /// Where each try starts.
    pub start: CarSnapshot,
    /// Metres driven along the track from the start to the end of a try.
    pub length_m: f64,
}

impl Stretch {
    /// The stretch before `failure` on a lap of `lap_length_m`, ending `past_m` beyond it;
    /// `None` when the failure carries no state to start from.
    pub fn before(failure: Failure, lap_length_m: f64, past_m: f64) -> Option<Self> {
        let start = failure.incident.before?;
        let to_failure = (failure.incident.s_m - start.s_m).rem_euclid(lap_length_m);
        Some(Self { failure, start, length_m: to_failure + past_m.max(0.0) })
    }
}

/// How a try ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TryOutcome {
    /// The car drove the whole stretch without a collision.
    Cleared,
    /// The car collided on the stretch.
    Collided,
    /// The car made too little progress (stopped, or turned round) and was put back.
    Stalled,
}

/// One try that ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct TryEnd {
    /// The failure practised.
    pub failure: u32,
    /// The try's number, from 1.
    pub attempt: u32,
    /// How it ended.
    pub outcome: TryOutcome,
}

/// Seconds a try may take beyond driving its stretch at walking pace, before it is given up.
const STALL_GRACE_S: f64 = 30.0;

/// A stretch being practised on a simulator.
#[derive(Debug, Clone)]
pub struct Practice {
    stretch: Stretch,
    attempt: u32,
    travelled_m: f64,
    last_s: f64,
    started_t: f64,
}

impl Practice {
    /// Puts the car at the stretch's start and begins the first try.
    pub fn begin(sim: &mut Simulator, stretch: Stretch) -> Self {
        sim.restore(&stretch.start);
        Self {
            stretch,
            attempt: 1,
            travelled_m: 0.0,
            last_s: sim.track_point().s,
            started_t: sim.time(),
        }
    }

    /// The stretch.
    pub fn stretch(&self) -> &Stretch {
        &self.stretch
    }

    /// The try in progress, from 1.
    pub fn attempt(&self) -> u32 {
        self.attempt
    }

    /// Metres driven along the track in this try.
    pub fn travelled_m(&self) -> f64 {
        self.travelled_m
    }

    /// Follows one physics step whose race events were `events`. When the try ended (the
    /// car passed the stretch's end, collided, or stalled) says how, without moving the car.
    pub fn follow(&mut self, sim: &Simulator, events: &RaceEvents) -> Option<TryEnd> {
        let s = sim.track_point().s;
        self.travelled_m += sim.track().line.delta_s(self.last_s, s);
        self.last_s = s;
        let outcome = if events.collision.is_some() {
            TryOutcome::Collided
        } else if self.travelled_m >= self.stretch.length_m {
            TryOutcome::Cleared
        } else if sim.time() - self.started_t > self.stretch.length_m / 3.0 + STALL_GRACE_S {
            TryOutcome::Stalled
        } else {
            return None;
        };
        Some(TryEnd { failure: self.stretch.failure.id, attempt: self.attempt, outcome })
    }

    /// Puts the car back at the stretch's start for the next try.
    pub fn again(&mut self, sim: &mut Simulator) {
        sim.restore(&self.stretch.start);
        self.attempt += 1;
        self.travelled_m = 0.0;
        self.last_s = sim.track_point().s;
        self.started_t = sim.time();
    }
}
