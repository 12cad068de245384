//! Race control: lap timing from start/finish crossings, the edge check (the method's criterion
//! 3) and collisions (criterion 1).
//!
//! Laps come from the car's *unwrapped* progress along the centerline: every step adds the signed
//! distance travelled along the lap, and a lap completes when progress passes the next whole lap.
//! A car creeping back and forth over the line, or driving backwards, never gains a lap, and one
//! that reverses over the line must first make that distance up.

use super::snapshot::CarSnapshot;
use super::track::{Segment, SideSign, Track, TrackPoint};

/// The result of one completed lap.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LapRecord {
    /// Lap time.
    pub time_s: f64,
    /// Edge excursions that started during the lap.
    pub edge_excursions: u32,
    /// Time spent with a wheel beyond an edge line.
    pub edge_time_s: f64,
    /// Collisions during the lap.
    pub collisions: u32,
    /// Top speed during the lap.
    pub max_speed_mph: f64,
}

impl LapRecord {
    /// No collision (criterion 1 for one lap).
    pub fn is_clean(&self) -> bool {
        self.collisions == 0
    }
}

/// What went wrong, where: an edge excursion starting or a collision, at the physics step it
/// happened.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Incident {
    /// What happened.
    pub kind: IncidentKind,
    /// The lap it happened in, from 1.
    pub lap: u32,
    /// Distance along the lap, metres.
    pub s_m: f64,
    /// The turn or straight.
    pub segment: Segment,
    /// Simulation time, seconds.
    pub t_s: f64,
    /// The car's state [`SimConfig::practice_lead_s`](super::SimConfig::practice_lead_s)
    /// before, or since it was last put somewhere when that is sooner: where practice starts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub before: Option<CarSnapshot>,
}

/// The kinds of [`Incident`].
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum IncidentKind {
    /// A wheel went beyond an edge line (criterion 3).
    EdgeExcursion,
    /// The car hit a wall or left the run-off (criterion 1).
    Collision,
}

impl IncidentKind {
    /// "edge excursion" or "collision".
    pub fn name(self) -> &'static str {
        match self {
            Self::EdgeExcursion => "edge excursion",
            Self::Collision => "collision",
        }
    }
}

/// Why the car's run was interrupted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum CollisionKind {
    /// Hit a wall or barrier.
    Wall,
    /// Left the run-off.
    OffCourse,
}

/// What happened during one race-control update.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RaceEvents {
    /// A lap was completed.
    pub lap: Option<LapRecord>,
    /// An edge excursion began.
    pub excursion_started: bool,
    /// The car collided; the simulator resets it.
    pub collision: Option<CollisionKind>,
}

/// The car's footprint relative to the track, as race control needs it.
#[derive(Debug, Clone, Copy)]
pub struct Footprint {
    /// Car centre on the track.
    pub at: TrackPoint,
    /// Heading relative to the centerline tangent.
    pub relative_heading: f64,
    /// Half wheelbase and half wheel track.
    pub wheels: [f64; 2],
    /// Half body length and width.
    pub body: [f64; 2],
}

impl Footprint {
    /// Lateral offsets of the four corners of a rectangle of half-size `half`.
    fn corner_offsets(&self, half: [f64; 2]) -> [f64; 4] {
        let (sin, cos) = self.relative_heading.sin_cos();
        let mut out = [0.0; 4];
        for (i, (lon, lat)) in
            [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)].into_iter().enumerate()
        {
            out[i] = self.at.d + lon * half[0] * sin + lat * half[1] * cos;
        }
        out
    }
}

/// Lap, edge and collision bookkeeping for one car.
#[derive(Debug, Clone)]
pub struct RaceControl {
    lap_length: f64,
    last_s: f64,
    progress: f64,
    laps: Vec<LapRecord>,
    lap_start_t: f64,
    current: LapRecord,
    off_edge: bool,
    total_excursions: u32,
    total_collisions: u32,
}

impl RaceControl {
    /// Race control for a car starting at `s` on `track` at time `t`.
    pub fn new(track: &Track, s: f64, t: f64) -> Self {
        Self {
            lap_length: track.length(),
            last_s: s,
            progress: 0.0,
            laps: Vec::new(),
            lap_start_t: t,
            current: LapRecord {
                time_s: 0.0,
                edge_excursions: 0,
                edge_time_s: 0.0,
                collisions: 0,
                max_speed_mph: 0.0,
            },
            off_edge: false,
            total_excursions: 0,
            total_collisions: 0,
        }
    }

    /// Updates after a physics step ending at time `t`, lasting `dt`.
    pub fn update(
        &mut self,
        track: &Track,
        t: f64,
        dt: f64,
        car: &Footprint,
        speed_mph: f64,
    ) -> RaceEvents {
        let mut events = RaceEvents::default();
        self.progress += track.line.delta_s(self.last_s, car.at.s);
        self.last_s = car.at.s;
        self.current.max_speed_mph = self.current.max_speed_mph.max(speed_mph);

        let half_width = track.width / 2.0;
        let off_edge = car.corner_offsets(car.wheels).iter().any(|d| d.abs() > half_width);
        if off_edge {
            self.current.edge_time_s += dt;
            if !self.off_edge {
                self.current.edge_excursions += 1;
                self.total_excursions += 1;
                events.excursion_started = true;
            }
        }
        self.off_edge = off_edge;

        let body = car.corner_offsets(car.body);
        let hit_wall = [1.0, -1.0].into_iter().any(|side: SideSign| {
            track.wall_at(car.at.s, side).is_some_and(|wall| body.iter().any(|d| d * side >= wall))
        });
        if hit_wall {
            events.collision = Some(CollisionKind::Wall);
        } else if car.at.d.abs() > half_width + track.runoff {
            events.collision = Some(CollisionKind::OffCourse);
        }
        if events.collision.is_some() {
            self.current.collisions += 1;
            self.total_collisions += 1;
            self.off_edge = false;
        }

        let completed = self.laps.len() as f64 + 1.0;
        if self.progress >= completed * self.lap_length {
            self.current.time_s = t - self.lap_start_t;
            self.laps.push(self.current);
            events.lap = Some(self.current);
            self.lap_start_t = t;
            self.current = LapRecord {
                time_s: 0.0,
                edge_excursions: 0,
                edge_time_s: 0.0,
                collisions: 0,
                max_speed_mph: speed_mph,
            };
        }
        events
    }

    /// Tells race control the car was moved to `s` (a reset): no progress is gained or lost.
    pub fn teleported(&mut self, s: f64) {
        self.last_s = s;
    }

    /// Completed laps.
    pub fn laps(&self) -> &[LapRecord] {
        &self.laps
    }

    /// Time into the current lap.
    pub fn lap_time(&self, t: f64) -> f64 {
        t - self.lap_start_t
    }

    /// The lap in progress so far.
    pub fn current_lap(&self) -> &LapRecord {
        &self.current
    }

    /// Fraction of the current lap covered (negative when behind the line).
    pub fn lap_progress(&self) -> f64 {
        self.progress / self.lap_length - self.laps.len() as f64
    }

    /// Whether a wheel is beyond an edge line now.
    pub fn off_edge(&self) -> bool {
        self.off_edge
    }

    /// Edge excursions since the start.
    pub fn total_excursions(&self) -> u32 {
        self.total_excursions
    }

    /// Collisions since the start.
    pub fn total_collisions(&self) -> u32 {
        self.total_collisions
    }
}
