//! The simulator proper: one car on one track, fixed-step physics, race control, and frames.
//!
//! Physics runs at a fixed step (100 Hz by default) and is deterministic: the same track, the
//! same starting state and the same input sequence give bit-identical results. Frames (camera
//! images plus telemetry) are produced every `physics_hz / frame_hz` steps. Pacing (real time
//! for interactive use, as fast as possible headless) belongs to whoever calls [`Simulator::step`].

use std::sync::Arc;

use super::camera::{CameraId, Moment, Pose, Renderer};
use super::car::{Car, CarParams, MPS_PER_MPH};
use super::controls::{Cameras, Controls, Frame, Truth};
use super::race::{Footprint, Incident, IncidentKind, RaceControl, RaceEvents};
use super::snapshot::{CarSnapshot, PRACTICE_LEAD_S, Trail};
use super::track::{Track, TrackPoint};

/// How a simulator is set up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Physics steps per second.
    pub physics_hz: u32,
    /// Frames per second (must divide `physics_hz`).
    pub frame_hz: u32,
    /// The speed cap, mph (the method's "variable maximum speed").
    pub speed_cap_mph: f64,
    /// The car.
    pub car: CarParams,
    /// Seconds before an incident that the state its [`Incident::before`] holds was taken.
    pub practice_lead_s: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            physics_hz: 100,
            frame_hz: 10,
            speed_cap_mph: 30.0,
            car: CarParams::default(),
            practice_lead_s: PRACTICE_LEAD_S,
        }
    }
}

/// Which cameras a frame should carry, and whether as JPEG too.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CameraRequest {
    /// Render the center camera.
    pub center: bool,
    /// Render the left and right cameras.
    pub sides: bool,
    /// Also JPEG-encode what is rendered.
    pub jpeg: bool,
}

impl CameraRequest {
    /// No images: telemetry only.
    pub const NONE: Self = Self { center: false, sides: false, jpeg: false };
    /// The center camera, raw (a model driving sees it as recorded: [`crate::model::recorded`]).
    pub const CENTER: Self = Self { center: true, sides: false, jpeg: false };
    /// The center camera as JPEG.
    pub const CENTER_JPEG: Self = Self { center: true, sides: false, jpeg: true };
    /// All three as JPEG (recording).
    pub const ALL_JPEG: Self = Self { center: true, sides: true, jpeg: true };
}

/// One car on one track.
#[derive(Debug, Clone)]
pub struct Simulator {
    track: Arc<Track>,
    config: SimConfig,
    car: Car,
    race: RaceControl,
    at: TrackPoint,
    step: u64,
    frame_seq: u64,
    collided_since_frame: bool,
    last_controls: Controls,
    /// The states of the last `practice_lead_s` seconds, one per frame.
    trail: Trail,
    /// The state before the incidents of the latest step, taken before a collision moved the car.
    lead_of_last_step: Option<CarSnapshot>,
}

impl Simulator {
    /// A car at rest on the start/finish line, in the center of the road.
    ///
    /// # Panics
    /// If `frame_hz` does not divide `physics_hz`.
    pub fn new(track: Arc<Track>, config: SimConfig) -> Self {
        assert!(
            config.physics_hz > 0
                && config.frame_hz > 0
                && config.physics_hz.is_multiple_of(config.frame_hz),
            "frame_hz must divide physics_hz"
        );
        let p = track.line.position(0.0);
        let heading = track.line.heading_at(0.0);
        let car = Car::new(config.car, p[0], p[1], heading, config.speed_cap_mph * MPS_PER_MPH);
        let race = RaceControl::new(&track, 0.0, 0.0);
        Self {
            track,
            config,
            car,
            race,
            at: TrackPoint { s: 0.0, d: 0.0 },
            step: 0,
            frame_seq: 0,
            collided_since_frame: false,
            last_controls: Controls::default(),
            trail: Trail::new(config.practice_lead_s),
            lead_of_last_step: None,
        }
    }

    /// Puts the car at rest (or at `speed_mps`) at track point `(s, d)`, aligned with the track.
    pub fn place(&mut self, s: f64, d: f64, speed_mps: f64) {
        let p = self.track.line.world(TrackPoint { s, d });
        let heading = self.track.line.heading_at(s);
        self.car.reset_to(p[0], p[1], heading);
        self.car.state.speed = speed_mps;
        self.at = self.track.line.project_near(p, s, 5.0);
        self.race.teleported(self.at.s);
        self.trail.clear();
    }

    /// The car's state now, to come back to with [`Self::restore`].
    pub fn snapshot(&self) -> CarSnapshot {
        let st = self.car.state;
        CarSnapshot {
            t_s: self.time(),
            x_m: st.x,
            y_m: st.y,
            heading_rad: st.heading,
            speed_mps: st.speed,
            steer_rad: st.steer,
            s_m: self.at.s,
        }
    }

    /// Puts the car exactly in the state `snapshot` holds (pose, speed, wheel angle). The
    /// clock runs on, so frame times stay in order; laps count on from where the car is put. A
    /// collision just before still shows on the next frame (it happened since the last one).
    pub fn restore(&mut self, snapshot: &CarSnapshot) {
        self.car.state = snapshot.car_state();
        self.at = self.track.line.project_near([snapshot.x_m, snapshot.y_m], snapshot.s_m, 5.0);
        self.race.teleported(self.at.s);
        self.trail.clear();
    }

    /// Physics step length.
    pub fn dt(&self) -> f64 {
        1.0 / f64::from(self.config.physics_hz)
    }

    /// Simulation time.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.dt()
    }

    /// Whether the next frame is due (call [`Self::frame`] before stepping on).
    pub fn frame_due(&self) -> bool {
        self.step.is_multiple_of(u64::from(self.config.physics_hz / self.config.frame_hz))
    }

    /// Advances one physics step under `controls`.
    pub fn step(&mut self, controls: Controls) -> RaceEvents {
        let dt = self.dt();
        let controls = controls.clamped();
        self.last_controls = controls;
        if self.frame_due() {
            self.trail.push(self.snapshot());
        }
        self.car.step(controls, dt);
        self.step += 1;
        let st = self.car.state;
        self.at = self.track.line.project_near([st.x, st.y], self.at.s, 6.0);
        let footprint = self.footprint();
        let events =
            self.race.update(&self.track, self.time(), dt, &footprint, st.speed / MPS_PER_MPH);
        self.lead_of_last_step = (events.excursion_started || events.collision.is_some())
            .then(|| self.trail.lead())
            .flatten();
        if events.collision.is_some() {
            // The car stops and is put back on the centerline where it left the track.
            self.collided_since_frame = true;
            let s = self.at.s;
            self.place(s, 0.0, 0.0);
        }
        events
    }

    /// The incidents `events` (what the last [`step`](Self::step) returned) report, placed
    /// where the car is now (after a collision: where it left the track).
    pub fn incidents(&self, events: &RaceEvents) -> impl Iterator<Item = Incident> + use<> {
        let kinds = [
            events.excursion_started.then_some(IncidentKind::EdgeExcursion),
            events.collision.map(|_| IncidentKind::Collision),
        ];
        let s = self.at.s;
        let (lap, segment, t_s) =
            (self.race.laps().len() as u32 + 1, self.track.segment_at(s), self.time());
        let before = self.lead_of_last_step;
        kinds.into_iter().flatten().map(move |kind| Incident {
            kind,
            lap,
            s_m: s,
            segment,
            t_s,
            before,
        })
    }

    fn footprint(&self) -> Footprint {
        let p = &self.car.params;
        Footprint {
            at: self.at,
            relative_heading: super::track::centerline::wrap_angle(
                self.car.state.heading - self.track.line.heading_at(self.at.s),
            ),
            wheels: [p.wheelbase_m / 2.0, p.track_m / 2.0],
            body: [p.body_m[0] / 2.0, p.body_m[1] / 2.0],
        }
    }

    /// The ground truth now.
    pub fn truth(&self) -> Truth {
        let st = self.car.state;
        Truth {
            x: st.x,
            y: st.y,
            heading: st.heading,
            s: self.at.s,
            lap: self.race.laps().len() as u32,
            lap_time_s: self.race.lap_time(self.time()),
            lap_progress: self.race.lap_progress(),
            lateral_offset_m: self.at.d,
            off_edge: self.race.off_edge(),
            collision: self.collided_since_frame,
            sliding: st.sliding,
        }
    }

    /// The current frame: telemetry, truth, and the requested camera images.
    pub fn frame(&mut self, renderer: &mut Renderer, request: CameraRequest) -> Frame {
        let pose = self.pose();
        let moment = self.moment();
        let render =
            |r: &mut Renderer, id| r.render_at(&self.track, pose, moment, id, request.jpeg);
        let cameras = Cameras {
            center: request.center.then(|| render(renderer, CameraId::Center)),
            left: request.sides.then(|| render(renderer, CameraId::Left)),
            right: request.sides.then(|| render(renderer, CameraId::Right)),
        };
        let truth = self.truth();
        let frame = Frame {
            t: self.time(),
            seq: self.frame_seq,
            cameras,
            speed_mph: self.car.state.speed / MPS_PER_MPH,
            steering_deg: self.car.state.steer.to_degrees(),
            throttle: self.car.state.throttle,
            truth: Some(truth),
        };
        self.frame_seq += 1;
        self.collided_since_frame = false;
        frame
    }

    /// When and how fast the car is, for rendering (the camera's drifts and bounce follow it).
    pub fn moment(&self) -> Moment {
        Moment {
            t_s: self.time(),
            speed_mps: self.car.state.speed,
            lap: self.race.laps().len() as u32,
            lateral_mps2: self.car.lateral_accel(),
        }
    }

    /// Where the car is, for rendering.
    pub fn pose(&self) -> Pose {
        Pose { x: self.car.state.x, y: self.car.state.y, heading: self.car.state.heading }
    }

    /// The car.
    pub fn car(&self) -> &Car {
        &self.car
    }

    /// The car's position relative to the track.
    pub fn track_point(&self) -> TrackPoint {
        self.at
    }

    /// The track.
    pub fn track(&self) -> &Arc<Track> {
        &self.track
    }

    /// Race control (laps, excursions, collisions).
    pub fn race(&self) -> &RaceControl {
        &self.race
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// Changes the speed cap.
    pub fn set_speed_cap_mph(&mut self, mph: f64) {
        self.config.speed_cap_mph = mph;
        self.car.speed_cap = mph * MPS_PER_MPH;
    }

    /// The controls applied at the last step.
    pub fn last_controls(&self) -> Controls {
        self.last_controls
    }
}
