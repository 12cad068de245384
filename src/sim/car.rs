//! Vehicle dynamics: a kinematic bicycle with a friction-circle grip limit, a steering-rate
//! limit, engine power, brakes, drag, and a speed cap; plus a PI cruise control.
//!
//! Why kinematic with a grip limit rather than a full tyre model: the method needs "too fast for
//! a corner slides wide" and exact operating points (80 mph holds on the speedway, 90 does not),
//! and a path-curvature limit of `a_lat_max / v^2` gives that deterministically, stays stable at
//! 100 Hz from standstill to 120 mph, and has parameters a user can reason about.

use super::controls::Controls;
use super::track::centerline::wrap_angle;

/// Metres per second in one mile per hour.
pub const MPS_PER_MPH: f64 = 0.447_04;

/// Car parameters. The defaults are a light sports car, tuned for the built-in tracks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarParams {
    /// Axle to axle.
    pub wheelbase_m: f64,
    /// Wheel track (left to right wheel centres).
    pub track_m: f64,
    /// Body length and width, for wall contact.
    pub body_m: [f64; 2],
    /// Wheel angle at full lock.
    pub max_steer_deg: f64,
    /// How fast the wheels turn.
    pub steer_rate_deg_s: f64,
    /// Mass.
    pub mass_kg: f64,
    /// Engine power at the wheels.
    pub power_w: f64,
    /// Total tyre grip (lateral and longitudinal share it: the friction circle).
    pub grip_mps2: f64,
    /// Deceleration at full brake (ABS holds it below the grip).
    pub brake_mps2: f64,
    /// Aerodynamic drag force per (m/s)^2.
    pub drag_n_per_mps2: f64,
    /// Rolling resistance force.
    pub rolling_n: f64,
}

impl CarParams {
    /// The path curvature the wheels ask for at wheel angle `steer` (radians; right is
    /// negative curvature), before the tyres' grip limits it.
    pub fn curvature_of(&self, steer: f64) -> f64 {
        -steer.tan() / self.wheelbase_m
    }
}

impl Default for CarParams {
    fn default() -> Self {
        Self {
            wheelbase_m: 2.7,
            track_m: 1.6,
            body_m: [4.5, 1.9],
            max_steer_deg: 25.0,
            steer_rate_deg_s: 120.0,
            mass_kg: 1200.0,
            power_w: 300_000.0,
            grip_mps2: 9.2,
            brake_mps2: 9.0,
            drag_n_per_mps2: 0.42,
            rolling_n: 180.0,
        }
    }
}

/// Where the car is and what it is doing.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CarState {
    /// World position of the car's centre.
    pub x: f64,
    /// World position of the car's centre.
    pub y: f64,
    /// Heading, radians counterclockwise from +x.
    pub heading: f64,
    /// Forward speed, never negative.
    pub speed: f64,
    /// Actual wheel angle, radians, positive right.
    pub steer: f64,
    /// Throttle executed after the speed cap.
    pub throttle: f64,
    /// The requested turn exceeded the grip: the car is sliding wide.
    pub sliding: bool,
}

/// One car on a flat world.
#[derive(Debug, Clone)]
pub struct Car {
    /// Its parameters.
    pub params: CarParams,
    /// Its state.
    pub state: CarState,
    /// The speed cap (the simulator's "maximum speed"), m/s.
    pub speed_cap: f64,
}

impl Car {
    /// A car at rest at a pose.
    pub fn new(params: CarParams, x: f64, y: f64, heading: f64, speed_cap: f64) -> Self {
        Self { params, state: CarState { x, y, heading, ..CarState::default() }, speed_cap }
    }

    /// Advances the car by `dt` seconds under `controls`.
    pub fn step(&mut self, controls: Controls, dt: f64) {
        let c = controls.clamped();
        let p = &self.params;
        let st = &mut self.state;
        let max_steer = p.max_steer_deg.to_radians();
        let target = c.steering * max_steer;
        let max_delta = p.steer_rate_deg_s.to_radians() * dt;
        st.steer += (target - st.steer).clamp(-max_delta, max_delta);

        let v = st.speed;
        // The governor fades the engine out over the last 0.5 m/s below the cap, as the Udacity
        // sim's maximum speed does, so a pinned throttle settles just under the cap.
        let governor = ((self.speed_cap - v) / 0.5).clamp(0.0, 1.0);
        st.throttle = c.throttle * governor;
        let traction_limit = p.grip_mps2 * p.mass_kg;
        let drive = st.throttle * (p.power_w / v.max(1.0)).min(traction_limit);
        let brake = if v > 0.0 { c.brake * p.brake_mps2 * p.mass_kg } else { 0.0 };
        let resist = if v > 0.0 { p.drag_n_per_mps2 * v * v + p.rolling_n } else { 0.0 };
        let tyre_long = (drive - brake) / p.mass_kg;

        // Friction circle: what the tyres spend on accelerating or braking is not there to turn.
        let lat_limit = (p.grip_mps2.powi(2) - tyre_long.powi(2)).max(0.0).sqrt();
        let wanted_curvature = p.curvature_of(st.steer);
        let v_mid = v.max(0.1);
        let limit_curvature = lat_limit / (v_mid * v_mid);
        let curvature = wanted_curvature.clamp(-limit_curvature, limit_curvature);
        st.sliding = wanted_curvature.abs() > limit_curvature;
        // A sliding car scrubs speed in proportion to how far past the limit it is asked to go.
        let scrub = if st.sliding {
            0.3 * (wanted_curvature.abs() - limit_curvature) * v_mid * v_mid
        } else {
            0.0
        };
        let accel = tyre_long - resist / p.mass_kg - scrub;
        let new_speed = (v + accel * dt).max(0.0);
        let mean_speed = 0.5 * (v + new_speed);
        let dist = mean_speed * dt;
        let mid_heading = st.heading + 0.5 * curvature * dist;
        st.x += dist * mid_heading.cos();
        st.y += dist * mid_heading.sin();
        st.heading = wrap_angle(st.heading + curvature * dist);
        st.speed = new_speed;
    }

    /// The sideways acceleration the car turns with now, m/s², positive turning left: the
    /// curvature its wheels ask for, as far as the tyres' grip allows.
    pub fn lateral_accel(&self) -> f64 {
        let v = self.state.speed;
        let wanted = self.params.curvature_of(self.state.steer) * v * v;
        wanted.clamp(-self.params.grip_mps2, self.params.grip_mps2)
    }

    /// Puts the car at rest at a pose (after a collision).
    pub fn reset_to(&mut self, x: f64, y: f64, heading: f64) {
        self.state = CarState { x, y, heading, ..CarState::default() };
    }
}

impl CarParams {
    /// Drag plus rolling resistance at `v`, as a throttle fraction (cruise feed-forward).
    pub fn hold_throttle(&self, v: f64) -> f64 {
        let force = self.drag_n_per_mps2 * v * v + self.rolling_n;
        (force / (self.power_w / v.max(1.0)).min(self.grip_mps2 * self.mass_kg)).clamp(0.0, 1.0)
    }
}

/// The time step for a cruise control fed once per frame at `t`, after the frame at `last_t`
/// (which becomes `t`): a first frame, or a gap of a second or more (a pause), counts as one
/// nominal 10 Hz frame, so the integral neither stalls nor jumps.
pub fn frame_step_s(last_t: &mut Option<f64>, t: f64) -> f64 {
    let dt = last_t.map_or(0.1, |last| t - last);
    *last_t = Some(t);
    if dt > 0.0 && dt < 1.0 { dt } else { 0.1 }
}

/// A PI cruise control that holds a set speed with throttle and brake (what steering-only models
/// drive with, and the expert's constant-speed mode).
#[derive(Debug, Clone, Default)]
pub struct CruiseControl {
    integral: f64,
}

impl CruiseControl {
    const KP: f64 = 0.35;
    const KI: f64 = 0.08;

    /// Throttle and brake to move `car` towards `set_mps`; `steering` passes through.
    pub fn update(&mut self, car: &Car, set_mps: f64, steering: f64, dt: f64) -> Controls {
        self.update_from_speed(&car.params, car.state.speed, set_mps, steering, dt)
    }

    /// The same, from a measured speed alone (a simulator link gives no more), with the
    /// feed-forward of a car like `params`.
    pub fn update_from_speed(
        &mut self,
        params: &CarParams,
        speed_mps: f64,
        set_mps: f64,
        steering: f64,
        dt: f64,
    ) -> Controls {
        let error = set_mps - speed_mps;
        self.integral = (self.integral + error * dt).clamp(-4.0, 4.0);
        let u = params.hold_throttle(set_mps) + Self::KP * error + Self::KI * self.integral;
        if u >= 0.0 {
            Controls { steering, throttle: u.min(1.0), brake: 0.0 }
        } else {
            Controls { steering, throttle: 0.0, brake: (-u * 0.5).min(1.0) }
        }
    }

    /// Forgets the accumulated error (after a reset or a change of set speed).
    pub fn reset(&mut self) {
        self.integral = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(car: &mut Car, controls: Controls, seconds: f64) {
        for _ in 0..(seconds * 100.0) as usize {
            car.step(controls, 0.01);
        }
    }

    #[test]
    fn the_speed_cap_holds_and_120_mph_is_reachable() {
        let mut car = Car::new(CarParams::default(), 0.0, 0.0, 0.0, 30.0 * MPS_PER_MPH);
        run(&mut car, Controls { throttle: 1.0, ..Controls::default() }, 30.0);
        let mph = car.state.speed / MPS_PER_MPH;
        assert!((29.0..=30.0).contains(&mph), "capped at {mph}");
        car.speed_cap = 125.0 * MPS_PER_MPH;
        run(&mut car, Controls { throttle: 1.0, ..Controls::default() }, 60.0);
        assert!(car.state.speed / MPS_PER_MPH > 120.0, "top {}", car.state.speed / MPS_PER_MPH);
    }

    #[test]
    fn braking_stops_the_car_and_drag_slows_it() {
        let mut car = Car::new(CarParams::default(), 0.0, 0.0, 0.0, 60.0);
        car.state.speed = 30.0;
        run(&mut car, Controls::default(), 2.0);
        assert!(car.state.speed < 30.0 && car.state.speed > 25.0, "coast {}", car.state.speed);
        run(&mut car, Controls { brake: 1.0, ..Controls::default() }, 5.0);
        assert!(car.state.speed.abs() < 1e-9, "stopped {}", car.state.speed);
    }

    #[test]
    fn steering_is_rate_limited_and_right_is_negative_curvature() {
        let mut car = Car::new(CarParams::default(), 0.0, 0.0, 0.0, 60.0);
        car.state.speed = 5.0;
        car.step(Controls { steering: 1.0, ..Controls::default() }, 0.01);
        assert!(
            (car.state.steer.to_degrees() - 1.2).abs() < 1e-9,
            "{}",
            car.state.steer.to_degrees()
        );
        run(&mut car, Controls { steering: 1.0, throttle: 0.05, brake: 0.0 }, 1.0);
        assert!((car.state.steer.to_degrees() - 25.0).abs() < 1e-9);
        assert!(car.state.heading < 0.0, "a right turn lowers the heading");
    }

    #[test]
    fn too_fast_for_the_corner_slides_wide() {
        let params = CarParams::default();
        // A steering angle asking for a 100 m radius circle.
        let steer = (params.wheelbase_m / 100.0).atan() / params.max_steer_deg.to_radians();
        for (speed, slides) in [(25.0, false), (35.0, true)] {
            let mut car = Car::new(params, 0.0, 0.0, 0.0, 100.0);
            car.state.speed = speed;
            car.state.steer = -steer * params.max_steer_deg.to_radians();
            let mut cruise = CruiseControl::default();
            let mut max_r: f64 = 0.0;
            for _ in 0..300 {
                let c = cruise.update(&car, speed, -steer, 0.01);
                car.step(c, 0.01);
                // The circle is centred at (0, 100) for a left turn.
                max_r = max_r.max((car.state.x.powi(2) + (car.state.y - 100.0).powi(2)).sqrt());
            }
            assert_eq!(car.state.sliding, slides, "speed {speed}");
            if slides {
                assert!(max_r > 110.0, "slid only to {max_r}");
            } else {
                assert!((max_r - 100.0).abs() < 2.0, "held {max_r}");
            }
        }
    }

    #[test]
    fn cruise_control_holds_the_set_speed() {
        let mut car = Car::new(CarParams::default(), 0.0, 0.0, 0.0, 60.0);
        let mut cruise = CruiseControl::default();
        for _ in 0..3000 {
            let c = cruise.update(&car, 20.0, 0.0, 0.01);
            car.step(c, 0.01);
        }
        assert!((car.state.speed - 20.0).abs() < 0.2, "speed {}", car.state.speed);
        for _ in 0..3000 {
            let c = cruise.update(&car, 10.0, 0.0, 0.01);
            car.step(c, 0.01);
        }
        assert!((car.state.speed - 10.0).abs() < 0.2, "slowed to {}", car.state.speed);
    }
}
