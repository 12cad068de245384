//! The scripted expert: a driver with privileged state (pose, track geometry) that produces the
//! diverse data the method asks for.
//!
//! Lateral: a plan of target offsets along the lap (right lane, left lane, lane changes at random
//! points, runs out to near an edge and back), followed by pure pursuit. Every manoeuvre is
//! checked against the grip it would need at the planned speed through the curvature ahead and is
//! postponed when it would not fit, so the expert stays clean at the method's speeds.
//! Longitudinal: cruise control at a set speed, or race mode (full throttle on straights, braking
//! to a grip-limited speed profile for the turns).

use super::car::{CarParams, CruiseControl};
use super::controls::Controls;
use super::rng::SplitMix64;
use super::simulator::Simulator;
use super::track::{Track, TrackPoint};

/// How the expert chooses its speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpeedMode {
    /// Hold this speed with the cruise control.
    Cruise {
        /// Set speed, m/s.
        set_mps: f64,
    },
    /// Brake for the turns, full throttle on the straights.
    Race,
}

/// Where the expert drives across the road.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinePolicy {
    /// Lanes, lane changes and edge runs, chosen at random (the method's data guidelines).
    Diverse,
    /// Stay in one lane (0 = leftmost).
    Lane(u32),
    /// Follow the centerline.
    Center,
}

/// Expert settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExpertConfig {
    /// Speed choice.
    pub speed: SpeedMode,
    /// Line choice.
    pub line: LinePolicy,
    /// Seed of the manoeuvre choices.
    pub seed: u64,
    /// Fraction of the tyres' grip the expert plans to use.
    pub grip_margin: f64,
}

impl Default for ExpertConfig {
    fn default() -> Self {
        Self {
            speed: SpeedMode::Cruise { set_mps: 13.4 },
            line: LinePolicy::Diverse,
            seed: 1,
            grip_margin: 0.9,
        }
    }
}

/// A smooth transition of the target offset between two odometer readings.
#[derive(Debug, Clone, Copy)]
struct Manoeuvre {
    start: f64,
    length: f64,
    from: f64,
    to: f64,
    /// Odometer reading at which the next manoeuvre is chosen.
    next_at: f64,
    /// Offset to return to after an edge run (None for plain lane changes).
    return_to: Option<f64>,
}

impl Manoeuvre {
    fn target(&self, odo: f64) -> f64 {
        let x = ((odo - self.start) / self.length).clamp(0.0, 1.0);
        self.from + (self.to - self.from) * 0.5 * (1.0 - (std::f64::consts::PI * x).cos())
    }
}

/// The scripted driver.
#[derive(Debug, Clone)]
pub struct Expert {
    config: ExpertConfig,
    car: CarParams,
    rng: SplitMix64,
    cruise: CruiseControl,
    plan: Manoeuvre,
    odometer: f64,
    last_s: f64,
    /// Race mode: target speed per centerline sample.
    profile: Vec<f64>,
}

impl Expert {
    /// An expert for `track`, driving a car with `car` parameters under a `speed_cap` (m/s).
    pub fn new(track: &Track, config: ExpertConfig, car: CarParams, speed_cap: f64) -> Self {
        let start_d = match config.line {
            LinePolicy::Center => 0.0,
            LinePolicy::Lane(l) => track.lane_center(l.min(track.lanes - 1)),
            LinePolicy::Diverse => track.lane_center(track.lanes - 1),
        };
        let plan = Manoeuvre {
            start: 0.0,
            length: 1.0,
            from: start_d,
            to: start_d,
            next_at: 100.0,
            return_to: None,
        };
        let profile = speed_profile(track, &car, config.grip_margin, speed_cap);
        Self {
            config,
            car,
            rng: SplitMix64::new(config.seed),
            cruise: CruiseControl::default(),
            plan,
            odometer: 0.0,
            last_s: 0.0,
            profile,
        }
    }

    /// Where the expert means the car to be now: its planned offset from the centerline, m.
    pub fn target_offset(&self) -> f64 {
        self.plan.target(self.odometer)
    }

    /// The expert's controls for the next physics step.
    pub fn control(&mut self, sim: &Simulator) -> Controls {
        let track = sim.track();
        let at = sim.track_point();
        let car = sim.car();
        let v = car.state.speed;
        self.odometer += track.line.delta_s(self.last_s, at.s);
        self.last_s = at.s;
        if self.odometer >= self.plan.next_at {
            self.plan = self.next_manoeuvre(track, v.max(self.planned_speed(track, at.s)));
        }

        // Pure pursuit towards the planned offset a speed-dependent distance ahead.
        let lookahead = (0.65 * v + 5.0).clamp(6.0, 40.0);
        let target_d = self.plan.target(self.odometer + lookahead);
        let goal = track.line.world(TrackPoint { s: at.s + lookahead, d: target_d });
        let dx = goal[0] - car.state.x;
        let dy = goal[1] - car.state.y;
        let alpha = super::track::centerline::wrap_angle(dy.atan2(dx) - car.state.heading);
        let distance = dx.hypot(dy).max(1.0);
        let wheel_angle = (2.0 * self.car.wheelbase_m * alpha.sin() / distance).atan();
        let steering = (-wheel_angle / self.car.max_steer_deg.to_radians()).clamp(-1.0, 1.0);

        let dt = sim.dt();
        let wanted = match self.config.speed {
            SpeedMode::Cruise { set_mps } => self.cruise.update(car, set_mps, steering, dt),
            SpeedMode::Race => {
                let target = self.planned_speed(track, at.s + v * 0.3);
                if v < target - 0.5 {
                    Controls { steering, throttle: 1.0, brake: 0.0 }
                } else if v > target + 0.5 {
                    Controls {
                        steering,
                        throttle: 0.0,
                        brake: ((v - target) * 0.4).clamp(0.0, 1.0),
                    }
                } else {
                    self.cruise.update(car, target, steering, dt)
                }
            }
        };
        self.within_friction_circle(car, wanted)
    }

    /// Like a driver feeling the tyres: throttle and brake limited to the grip the turn leaves.
    fn within_friction_circle(&self, car: &super::car::Car, mut c: Controls) -> Controls {
        let v = car.state.speed;
        let lateral = v * v * car.state.steer.tan().abs() / self.car.wheelbase_m;
        let budget = ((0.97 * self.car.grip_mps2).powi(2) - lateral * lateral).max(0.0).sqrt();
        let drive_force =
            (self.car.power_w / v.max(1.0)).min(self.car.grip_mps2 * self.car.mass_kg);
        c.throttle = c.throttle.min(budget * self.car.mass_kg / drive_force);
        c.brake = c.brake.min(budget / self.car.brake_mps2);
        c
    }

    fn planned_speed(&self, track: &Track, s: f64) -> f64 {
        match self.config.speed {
            SpeedMode::Cruise { set_mps } => set_mps,
            SpeedMode::Race => {
                let i = (track.line.wrap_s(s) / track.line.spacing) as usize % self.profile.len();
                self.profile[i]
            }
        }
    }

    /// Chooses what to do next, or postpones when the grip would not allow it.
    fn next_manoeuvre(&mut self, track: &Track, speed: f64) -> Manoeuvre {
        let here = self.plan.to;
        let hold = |odo: f64, at: f64| Manoeuvre {
            start: odo,
            length: 1.0,
            from: at,
            to: at,
            next_at: odo + 20.0,
            return_to: None,
        };
        let odo = self.odometer;
        if let Some(back) = self.plan.return_to {
            let length = 50.0 + 2.5 * speed;
            return if self.fits(track, speed, here, back, length) {
                Manoeuvre {
                    start: odo,
                    length,
                    from: here,
                    to: back,
                    next_at: odo + length + self.rng.range(50.0, 250.0),
                    return_to: None,
                }
            } else {
                Manoeuvre { return_to: Some(back), ..hold(odo, here) }
            };
        }
        let LinePolicy::Diverse = self.config.line else {
            return Manoeuvre { next_at: odo + 1.0e9, ..hold(odo, here) };
        };
        let hw = track.width / 2.0;
        let right_lane = track.lane_center(track.lanes - 1);
        let left_lane = track.lane_center(0);
        let roll = self.rng.next_f64();
        let (to, return_to) = if roll < 0.35 {
            (
                if (here - left_lane).abs() < (here - right_lane).abs() {
                    right_lane
                } else {
                    left_lane
                },
                None,
            )
        } else if roll < 0.8 {
            // Out to near the edge on the side we are on, then back: wheels 0.6-1.0 m inside.
            let side = if here >= 0.0 { 1.0 } else { -1.0 };
            let clearance = self.car.track_m / 2.0 + self.rng.range(0.6, 1.0);
            (side * (hw - clearance), Some(here))
        } else {
            return Manoeuvre { next_at: odo + self.rng.range(100.0, 300.0), ..hold(odo, here) };
        };
        let length = (50.0 + 2.5 * speed) * self.rng.range(0.8, 1.5);
        if !self.fits(track, speed, here, to, length) {
            return hold(odo, here);
        }
        let linger = if return_to.is_some() {
            self.rng.range(20.0, 80.0)
        } else {
            self.rng.range(100.0, 400.0)
        };
        Manoeuvre { start: odo, length, from: here, to, next_at: odo + length + linger, return_to }
    }

    /// Whether moving from offset `from` to `to` over `length` metres fits within the grip at
    /// `speed` through the curvature ahead (and for a while at the new offset).
    fn fits(&self, track: &Track, speed: f64, from: f64, to: f64, length: f64) -> bool {
        let s0 = self.last_s;
        let extra = (to - from).abs() / 2.0 * (std::f64::consts::PI / length).powi(2);
        let limit = self.config.grip_margin * self.car.grip_mps2;
        let mut x = 0.0;
        while x <= length + 150.0 {
            let s = s0 + x;
            let k = track.line.curvature_at(s);
            let d = match (x < length, k >= 0.0) {
                (true, true) => from.max(to),
                (true, false) => from.min(to),
                (false, _) => to,
            };
            let path_k = k.abs() / (1.0 - k * d).max(0.5) + if x < length { extra } else { 0.0 };
            let v = speed.max(self.planned_speed(track, s));
            if v * v * path_k > limit {
                return false;
            }
            x += 5.0;
        }
        true
    }
}

/// The race-mode speed profile: grip-limited in the turns, with braking distance before them.
fn speed_profile(track: &Track, car: &CarParams, margin: f64, cap: f64) -> Vec<f64> {
    let line = &track.line;
    let n = line.len();
    let lateral = margin * car.grip_mps2;
    let mut v: Vec<f64> = line
        .curvature
        .iter()
        .map(|k| {
            // The inside lane is the tightest path the expert takes.
            let path_k = k.abs() / (1.0 - k.abs() * track.width / 4.0).max(0.5);
            (lateral / path_k.max(1e-6)).sqrt().min(cap)
        })
        .collect();
    // Braking shares the friction circle with cornering: plan with a gentle deceleration.
    let decel = 0.55 * car.grip_mps2;
    for _ in 0..2 {
        for i in (0..n).rev() {
            let next = v[(i + 1) % n];
            v[i] = v[i].min((next * next + 2.0 * decel * line.spacing).sqrt());
        }
    }
    v
}
