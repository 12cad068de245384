//! Keyboard driving: held keys become smoothly ramped steering, throttle and brake.
//!
//! Two ways of knowing a key is held. With the kitty keyboard protocol the terminal reports
//! press and release, so a key is held exactly from one to the other. Without it (tmux, xterm,
//! GNOME Terminal, Konsole) there are only presses and auto-repeats: a first press counts as
//! held for `first_hold_s` (longer than the usual 250-600 ms repeat delay), and each further
//! press while held extends it by `repeat_hold_s` (longer than the repeat interval), so a held
//! key stays held and a released one lets go within a repeat interval or two. Either way the
//! outputs ramp toward their targets at configurable rates, which makes a keyboard drive
//! like an analog stick rather than a switch. Pure: time comes in as arguments.

use super::action::Action;
use super::keymap::DrivingConfig;
use crate::sim::Controls;

/// How key holds are known.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyReporting {
    /// Real press and release events (kitty keyboard protocol).
    PressRelease,
    /// Presses and auto-repeats only; holds are inferred.
    RepeatFallback,
}

#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Hold {
    down: bool,
    until: f64,
}

/// Ramped controls from held keys.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyboardDriver {
    config: DrivingConfig,
    reporting: KeyReporting,
    /// Throttle, brake, left, right.
    holds: [Hold; 4],
    controls: Controls,
    at: f64,
}

/// Integration step of the ramps, seconds.
const STEP_S: f64 = 0.005;
/// The immediate effect of a press: one tick (10 ms) of its ramp.
const KICK_S: f64 = 0.01;

fn slot(action: Action) -> Option<usize> {
    match action {
        Action::Throttle => Some(0),
        Action::Brake => Some(1),
        Action::SteerLeft => Some(2),
        Action::SteerRight => Some(3),
        _ => None,
    }
}

fn approach(value: f64, target: f64, rate: f64, dt: f64) -> f64 {
    let step = rate * dt;
    if value < target { (value + step).min(target) } else { (value - step).max(target) }
}

impl KeyboardDriver {
    /// At rest, in the fallback mode until the terminal is known to report releases.
    pub fn new(config: DrivingConfig) -> Self {
        Self {
            config,
            reporting: KeyReporting::RepeatFallback,
            holds: [Hold::default(); 4],
            controls: Controls::default(),
            at: 0.0,
        }
    }

    /// How holds are being detected.
    pub fn reporting(&self) -> KeyReporting {
        self.reporting
    }

    /// Switches the detection mode (when keyboard enhancement turns out to be available).
    pub fn set_reporting(&mut self, reporting: KeyReporting) {
        self.reporting = reporting;
        self.holds = [Hold::default(); 4];
    }

    /// A press (or an auto-repeat, which fallback terminals send as presses) at `now`.
    pub fn press(&mut self, action: Action, now: f64) {
        self.advance(now);
        let Some(i) = slot(action) else { return };
        let was_held = self.held(i, now);
        let hold = &mut self.holds[i];
        match self.reporting {
            KeyReporting::PressRelease => hold.down = true,
            KeyReporting::RepeatFallback => {
                let extra =
                    if was_held { self.config.repeat_hold_s } else { self.config.first_hold_s };
                hold.until = hold.until.max(now + extra);
            }
        }
        if !was_held {
            // The press acts at once: one step of its ramp goes out with the very next command
            // instead of waiting for the next tick.
            self.kick(i);
        }
    }

    fn kick(&mut self, i: usize) {
        let c = self.config;
        let dt = KICK_S;
        let v = &mut self.controls;
        match i {
            0 => v.throttle = approach(v.throttle, 1.0, c.throttle_rate, dt),
            1 => v.brake = approach(v.brake, 1.0, c.brake_rate, dt),
            2 => v.steering = approach(v.steering, -1.0, c.steer_rate.max(c.steer_return_rate), dt),
            _ => v.steering = approach(v.steering, 1.0, c.steer_rate.max(c.steer_return_rate), dt),
        }
    }

    /// A release at `now` (only terminals with the kitty protocol send these).
    pub fn release(&mut self, action: Action, now: f64) {
        self.advance(now);
        if let Some(i) = slot(action) {
            self.holds[i] = Hold::default();
        }
    }

    /// Lets go of everything (focus lost, mode switch).
    pub fn release_all(&mut self, now: f64) {
        self.advance(now);
        self.holds = [Hold::default(); 4];
    }

    fn held(&self, i: usize, t: f64) -> bool {
        let h = self.holds[i];
        h.down || t < h.until
    }

    /// Whether any driving key is held at `now`.
    pub fn any_held(&self, now: f64) -> bool {
        (0..4).any(|i| self.held(i, now))
    }

    /// Integrates the ramps up to `now` and returns the controls.
    pub fn advance(&mut self, now: f64) -> Controls {
        let c = self.config;
        while self.at < now {
            let dt = STEP_S.min(now - self.at);
            let t = self.at;
            let steer_target =
                f64::from(u8::from(self.held(3, t))) - f64::from(u8::from(self.held(2, t)));
            let s = self.controls.steering;
            // Moving toward center (releasing, or reversing) uses the faster of the two rates.
            let rate = if steer_target == 0.0 || steer_target * s < 0.0 {
                c.steer_return_rate.max(if steer_target == 0.0 { 0.0 } else { c.steer_rate })
            } else {
                c.steer_rate
            };
            self.controls.steering = approach(s, steer_target, rate, dt);
            self.controls.throttle = if self.held(0, t) {
                approach(self.controls.throttle, 1.0, c.throttle_rate, dt)
            } else {
                approach(self.controls.throttle, 0.0, c.throttle_release_rate, dt)
            };
            self.controls.brake = if self.held(1, t) {
                approach(self.controls.brake, 1.0, c.brake_rate, dt)
            } else {
                approach(self.controls.brake, 0.0, c.brake_release_rate, dt)
            };
            self.at += dt;
        }
        self.at = self.at.max(now);
        self.controls
    }

    /// Starts the ramps from `controls` (a takeover continues from what the model was doing).
    pub fn seed(&mut self, controls: Controls, now: f64) {
        self.advance(now);
        self.controls = controls.clamped();
    }

    /// The controls as of the last [`advance`](Self::advance).
    pub fn controls(&self) -> Controls {
        self.controls
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn driver(reporting: KeyReporting) -> KeyboardDriver {
        let mut d = KeyboardDriver::new(DrivingConfig::default());
        d.set_reporting(reporting);
        d
    }

    #[test]
    fn press_release_ramps_up_while_held_and_returns_to_center() {
        let mut d = driver(KeyReporting::PressRelease);
        d.press(Action::SteerRight, 1.0);
        assert!(
            (d.controls().steering - 0.04).abs() < 1e-9,
            "the press acts at once (10 ms at 4/s)"
        );
        let c = d.advance(1.2);
        assert!((c.steering - 0.54).abs() < 1e-9, "then 2.5/s for 0.2 s: {}", c.steering);
        assert_eq!(d.advance(2.0).steering, 1.0, "saturates at full lock");
        d.release(Action::SteerRight, 2.0);
        assert!((d.advance(2.1).steering - 0.6).abs() < 1e-9, "returns at 4/s");
        assert_eq!(d.advance(3.0).steering, 0.0);
    }

    #[test]
    fn fallback_holds_through_the_repeat_delay_and_lets_go_after_repeats_stop() {
        let mut d = driver(KeyReporting::RepeatFallback);
        d.press(Action::Throttle, 0.0);
        // The terminal's repeat delay: no events for 0.5 s, still held.
        assert!(d.any_held(0.5));
        // Repeats every 33 ms until the key is released at 1.0 s.
        let mut t = 0.5;
        while t < 1.0 {
            d.press(Action::Throttle, t);
            t += 0.033;
        }
        assert!(d.any_held(1.05));
        assert!(!d.any_held(1.0 + 0.12 + 0.033), "released within one repeat hold");
        let c = d.advance(1.0);
        assert!((c.throttle - 1.0).abs() < 1e-9 && c.brake == 0.0, "{c:?}");
    }

    #[test]
    fn a_single_tap_gives_a_bounded_pulse() {
        let mut d = driver(KeyReporting::RepeatFallback);
        d.press(Action::SteerLeft, 0.0);
        let peak = d.advance(0.55).steering;
        assert!((peak + 1.0).abs() < 1e-9 || (-1.0..-0.5).contains(&peak), "{peak}");
        assert_eq!(d.advance(1.0).steering, 0.0);
    }

    #[test]
    fn opposite_keys_cancel_and_reversal_is_quick() {
        let mut d = driver(KeyReporting::PressRelease);
        d.press(Action::SteerLeft, 0.0);
        d.press(Action::SteerRight, 0.0);
        assert_eq!(d.advance(0.5).steering, 0.0);
        d.release(Action::SteerLeft, 0.5);
        d.advance(1.0);
        d.release(Action::SteerRight, 1.0);
        d.press(Action::SteerLeft, 1.0);
        // From +1 toward -1: 4/s while crossing center.
        assert!(d.advance(1.2).steering < 0.3);
    }
}
