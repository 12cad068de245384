//! Keyboard driving: held keys become smoothly ramped steering, throttle and brake.
//!
//! Two ways of knowing a key is held. With the kitty keyboard protocol the terminal reports
//! press and release, so a key is held exactly from one to the other. Without it (tmux, xterm,
//! GNOME Terminal, Konsole) there are only presses and auto-repeats, and a tap cannot be told
//! from the start of a hold until the terminal's repeat delay (250-600 ms) has passed.
//!
//! So in that fallback a steering press is first a *tap*: the steering moves at once by
//! `tap_steer` (a nudge, from center or from the current lock on that side) and stays there for
//! `first_hold_s`, long enough for the first auto-repeat to arrive. Another press more than
//! `repeat_hold_s` after the previous one is another tap and adds another nudge; presses closer
//! together than that are auto-repeats, which mean the key is held: the steering then ramps at
//! `steer_rate` toward full lock while repeats keep coming. When they stop (or the tap's time
//! runs out) the steering returns to center at `steer_return_rate`. A tap can therefore never
//! swing past its nudge, whatever the repeat delay, which the old "held for the repeat delay"
//! reading could not promise: at highway speed a tenth of the lock is already a hard turn.
//!
//! Throttle and brake treat a first press as held for `first_hold_s` and each repeat as
//! extending it by `repeat_hold_s`. Either way the outputs ramp toward their targets, which
//! makes a keyboard drive like an analog stick rather than a switch. Pure: time comes in as
//! arguments.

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
    /// Down by a press event (press and release reporting).
    down: bool,
    /// Fallback: held until then.
    until: f64,
    /// Fallback: the latest press, to tell auto-repeats from taps.
    last_press: f64,
    /// Fallback: auto-repeats arrived, so the key is held rather than tapped.
    repeating: bool,
    /// Fallback, steer keys: where the taps so far put the steering.
    tap_level: f64,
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

/// The steering direction of a steer slot.
fn direction(i: usize) -> f64 {
    if i == 2 { -1.0 } else { 1.0 }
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
        match self.reporting {
            KeyReporting::PressRelease => {
                self.holds[i].down = true;
                if !was_held {
                    // The press acts at once: one step of its ramp goes out with the very next
                    // command instead of waiting for the next tick.
                    self.kick(i);
                }
            }
            KeyReporting::RepeatFallback if i >= 2 => self.steer_press(i, was_held, now),
            KeyReporting::RepeatFallback => {
                let c = self.config;
                let hold = &mut self.holds[i];
                let extra = if was_held { c.repeat_hold_s } else { c.first_hold_s };
                hold.until = hold.until.max(now + extra);
                if !was_held {
                    self.kick(i);
                }
            }
        }
    }

    /// A steer key in the fallback: a tap nudges, auto-repeats ramp (see the module docs).
    fn steer_press(&mut self, i: usize, was_held: bool, now: f64) {
        let c = self.config;
        let dir = direction(i);
        let s = self.controls.steering;
        let hold = &mut self.holds[i];
        let auto_repeat = was_held && now - hold.last_press <= c.repeat_hold_s;
        hold.last_press = now;
        if auto_repeat {
            hold.repeating = true;
            hold.until = hold.until.max(now + c.repeat_hold_s);
            return;
        }
        if !was_held {
            hold.repeating = false;
            // From center, or from the lock already on this side: a tap never pulls back. When
            // the steering does not return by itself, taps trim it from where it is.
            hold.tap_level = if c.steer_return_rate > 0.0 { dir * (dir * s).max(0.0) } else { s };
        }
        if !hold.repeating {
            hold.tap_level = (hold.tap_level + dir * c.tap_steer).clamp(-1.0, 1.0);
            self.controls.steering = hold.tap_level;
        }
        hold.until = hold.until.max(now + c.first_hold_s);
    }

    fn kick(&mut self, i: usize) {
        let c = self.config;
        let dt = KICK_S;
        let v = &mut self.controls;
        match i {
            0 => v.throttle = approach(v.throttle, 1.0, c.throttle_rate, dt),
            1 => v.brake = approach(v.brake, 1.0, c.brake_rate, dt),
            _ => {
                let rate = c.steer_rate.max(c.steer_return_rate);
                v.steering = approach(v.steering, direction(i), rate, dt);
            }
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

    /// Where a steer key pulls the steering at `t`: full lock while held, its tap level while
    /// only tapped, nothing once let go.
    fn steer_pull(&self, i: usize, t: f64) -> f64 {
        let h = self.holds[i];
        if !self.held(i, t) {
            0.0
        } else if h.down || h.repeating {
            direction(i)
        } else {
            h.tap_level
        }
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
            let steer_target = (self.steer_pull(2, t) + self.steer_pull(3, t)).clamp(-1.0, 1.0);
            let s = self.controls.steering;
            // Moving toward center (releasing, or reversing) uses the faster of the two rates.
            let rate =
                if steer_target == 0.0 || steer_target * s < 0.0 || s.abs() > steer_target.abs() {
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

    /// Lets go of throttle and brake (holding the speed means the foot is off the pedals, even
    /// while a repeat-only terminal still counts a key just released as held).
    pub fn release_pedals(&mut self, now: f64) {
        self.advance(now);
        self.holds[0] = Hold::default();
        self.holds[1] = Hold::default();
    }

    /// Whether the throttle or brake key is held at `now` (a takeover then stops holding the
    /// speed).
    pub fn pedal_held(&self, now: f64) -> bool {
        self.held(0, now) || self.held(1, now)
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

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn press_release_ramps_up_while_held_and_returns_to_center() {
        let c = DrivingConfig::default();
        let mut d = driver(KeyReporting::PressRelease);
        d.press(Action::SteerRight, 1.0);
        let kick = c.steer_rate.max(c.steer_return_rate) * KICK_S;
        assert!(close(d.controls().steering, kick), "the press acts at once");
        let s = d.advance(1.2).steering;
        assert!(close(s, kick + 0.2 * c.steer_rate), "then steer_rate for 0.2 s: {s}");
        assert_eq!(d.advance(3.0).steering, 1.0, "saturates at full lock");
        d.release(Action::SteerRight, 3.0);
        let s = d.advance(3.1).steering;
        assert!(close(s, 1.0 - 0.1 * c.steer_return_rate), "returns at steer_return_rate: {s}");
        assert_eq!(d.advance(5.0).steering, 0.0);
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
        assert!(c.throttle > 0.9 && c.brake == 0.0, "{c:?}");
    }

    #[test]
    fn a_fallback_tap_is_one_nudge_held_through_the_repeat_delay_then_released() {
        let c = DrivingConfig::default();
        let mut d = driver(KeyReporting::RepeatFallback);
        d.press(Action::SteerLeft, 0.0);
        assert!(close(d.controls().steering, -c.tap_steer), "the nudge acts at once");
        assert!(close(d.advance(c.first_hold_s - 0.01).steering, -c.tap_steer), "and stays");
        let mut peak: f64 = 0.0;
        let mut t = c.first_hold_s;
        while t < 2.0 {
            peak = peak.max(d.advance(t).steering.abs());
            t += 0.01;
        }
        assert!(peak <= c.tap_steer + 1e-9, "a tap never steers past its nudge: {peak}");
        assert_eq!(d.advance(2.0).steering, 0.0, "and lets go");
    }

    #[test]
    fn fallback_taps_add_up_and_a_tap_on_the_other_side_starts_from_center() {
        let c = DrivingConfig::default();
        let mut d = driver(KeyReporting::RepeatFallback);
        for k in 0..3 {
            d.press(Action::SteerRight, f64::from(k) * 0.2);
        }
        assert!(close(d.advance(0.45).steering, 3.0 * c.tap_steer), "{:?}", d.controls());
        // After a left tap the right taps let go, and the left one pulls from center.
        d.press(Action::SteerLeft, 1.5);
        assert!(close(d.controls().steering, -c.tap_steer), "{:?}", d.controls());
    }

    #[test]
    fn a_fallback_hold_ramps_to_full_lock_after_the_repeat_delay_and_returns_after_release() {
        let c = DrivingConfig::default();
        let mut d = driver(KeyReporting::RepeatFallback);
        // A held key: one press, the 0.5 s repeat delay, then repeats every 33 ms for 3 s.
        d.press(Action::SteerLeft, 0.0);
        let mut t = 0.5;
        let mut full_lock_at = None;
        while t < 3.5 {
            d.press(Action::SteerLeft, t);
            if full_lock_at.is_none() && d.advance(t).steering <= -1.0 {
                full_lock_at = Some(t);
            }
            t += 0.033;
        }
        // The first repeat is a second tap, the next ones ramp at steer_rate.
        let expected = 0.5 + 0.033 + (1.0 - 2.0 * c.tap_steer) / c.steer_rate;
        let at = full_lock_at.expect("reaches full lock");
        assert!((at - expected).abs() < 0.05, "full lock at {at}, expected {expected}");
        let released = t - 0.033;
        let s = d.advance(released + c.repeat_hold_s + 0.2).steering;
        assert!(
            (s - (-1.0 + 0.2 * c.steer_return_rate)).abs() < 0.01,
            "returns at steer_return_rate: {s}"
        );
    }

    #[test]
    fn opposite_keys_cancel_and_reversal_is_quick() {
        let mut d = driver(KeyReporting::PressRelease);
        d.press(Action::SteerLeft, 0.0);
        d.press(Action::SteerRight, 0.0);
        assert_eq!(d.advance(0.5).steering, 0.0);
        d.release(Action::SteerLeft, 0.5);
        d.advance(3.0);
        d.release(Action::SteerRight, 3.0);
        d.press(Action::SteerLeft, 3.0);
        // From +1 toward -1 at the return rate while crossing center.
        let c = DrivingConfig::default();
        let s = d.advance(3.2).steering;
        assert!(s < 1.0 - 0.2 * c.steer_return_rate + 0.05, "{s}");
    }
}
