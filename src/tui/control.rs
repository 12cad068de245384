//! Who drives, and with what: the expert's command from keyboard and gamepad, the
//! manual / autonomous / intervening modes, and the HG-DAgger style takeover and hand-back.
//!
//! Pure state: every method takes the time as an argument and returns the link commands the
//! change needs.

use std::collections::BTreeMap;

use crate::input::gamepad::PadAxis;
use crate::input::keyboard::KeyboardDriver;
use crate::input::keymap::Keymap;
use crate::link::{DrivenBy, LinkCommand};
use crate::recording::ControlMode;
use crate::sim::Controls;

/// Who is in control, as the big indicator shows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The expert drives.
    Manual,
    /// The model drives.
    Autonomous,
    /// The model was driving and the expert took over.
    Intervening,
}

impl Mode {
    /// What the recording's `control` column says.
    pub fn control_mode(self) -> ControlMode {
        match self {
            Self::Manual => ControlMode::Manual,
            Self::Autonomous => ControlMode::Autonomous,
            Self::Intervening => ControlMode::Intervention,
        }
    }
}

/// Below this a takeover leaves the pedals to the expert: holding a standstill would only
/// brake.
const MIN_HOLD_MPH: f64 = 2.0;

fn speed_worth_holding(mph: f64) -> Option<f64> {
    (mph >= MIN_HOLD_MPH).then_some(mph)
}

/// The expert's input devices and the mode.
#[derive(Debug, Clone)]
pub struct Control {
    /// Who drives.
    pub mode: Mode,
    /// Keyboard ramps.
    pub keyboard: KeyboardDriver,
    /// Raw pad axis values, for shaping and the calibration view.
    pub pad_raw: BTreeMap<PadAxis, f64>,
    /// The expert's command now (keyboard and pad combined).
    pub expert: Controls,
    /// When the latest expert input event arrived, until a command carrying it goes out.
    pub pending_input_t: Option<f64>,
    /// When the expert last gave input past the takeover threshold.
    pub last_active_t: f64,
    /// When the current intervention began.
    pub intervention_t: Option<f64>,
    /// Interventions so far.
    pub interventions: u32,
    /// The speed the link holds while the expert only steers (after a takeover or a hand-over
    /// from an evaluation), until a pedal is touched.
    pub hold_mph: Option<f64>,
    sent: Option<Controls>,
}

impl Control {
    /// Manual, at rest.
    pub fn new(keymap: &Keymap) -> Self {
        Self {
            mode: Mode::Manual,
            keyboard: KeyboardDriver::new(keymap.driving),
            pad_raw: BTreeMap::new(),
            expert: Controls::default(),
            pending_input_t: None,
            last_active_t: 0.0,
            intervention_t: None,
            interventions: 0,
            hold_mph: None,
            sent: None,
        }
    }

    /// The shaped pad command.
    pub fn pad_controls(&self, keymap: &Keymap) -> Controls {
        let raw = |axis| self.pad_raw.get(&axis).copied().unwrap_or(0.0);
        let a = &keymap.axes;
        Controls {
            steering: a.steering_shaping.shape(raw(a.steering)),
            throttle: a.throttle_shaping.shape(raw(a.throttle)).max(0.0),
            brake: a.brake_shaping.shape(raw(a.brake)).max(0.0),
        }
    }

    /// Recomputes the expert command at `now`; returns the commands to send (the command
    /// itself when it changed, and a takeover or hand-back when one happens).
    /// `executed` is the command in effect, which a takeover starts the keyboard ramps from;
    /// `cruise_mph` is the speed a takeover keeps until the expert touches a pedal.
    pub fn refresh(
        &mut self,
        keymap: &Keymap,
        now: f64,
        key_pressed: bool,
        executed: Controls,
        cruise_mph: f64,
    ) -> Vec<LinkCommand> {
        let pad = self.pad_controls(keymap);
        let threshold = keymap.driving.takeover_threshold;
        if self.mode == Mode::Autonomous && self.keyboard.any_held(now) && !key_pressed {
            // Held keys left over from before engaging: they take over from the model's command.
            self.keyboard.seed(executed, now);
        }
        let keys = self.keyboard.advance(now);
        // The stick wins where it is off center; triggers and keys add up to the larger.
        self.expert = Controls {
            steering: if pad.steering == 0.0 { keys.steering } else { pad.steering },
            throttle: keys.throttle.max(pad.throttle),
            brake: keys.brake.max(pad.brake),
        };
        let e = self.expert;
        let active = key_pressed
            || self.keyboard.any_held(now)
            || pad.steering.abs().max(pad.throttle).max(pad.brake) > threshold;
        if active {
            self.last_active_t = now;
        }
        let pedal = self.keyboard.pedal_held(now) || pad.throttle.max(pad.brake) > threshold;
        let mut out = Vec::new();
        match self.mode {
            Mode::Autonomous if active => {
                self.mode = Mode::Intervening;
                self.intervention_t = Some(now);
                self.interventions += 1;
                out.push(LinkCommand::DriveBy(DrivenBy::Expert));
                if !pedal {
                    out.extend(self.set_hold(speed_worth_holding(cruise_mph)));
                }
            }
            Mode::Intervening
                if keymap.driving.hand_back_quiet_s > 0.0
                    && now - self.last_active_t >= keymap.driving.hand_back_quiet_s =>
            {
                out.extend(self.hand_back(now));
            }
            _ => {}
        }
        if pedal && self.hold_mph.is_some() {
            out.extend(self.set_hold(None));
        }
        if self.sent != Some(e) || !out.is_empty() || self.pending_input_t.is_some() {
            self.sent = Some(e);
            // Only the first command after an input carries its time: the latency it measures
            // is input event to simulator, not the length of a ramp.
            out.insert(
                0,
                LinkCommand::Expert { controls: e, input_t: self.pending_input_t.take() },
            );
        }
        out
    }

    /// Starts autonomous driving, seeding nothing: the model's first decision takes over.
    pub fn engage(&mut self, now: f64) -> Vec<LinkCommand> {
        self.keyboard.release_all(now);
        self.mode = Mode::Autonomous;
        self.intervention_t = None;
        let mut out = vec![LinkCommand::DriveBy(DrivenBy::Pilot)];
        out.extend(self.set_hold(None));
        out
    }

    /// Back to manual, holding `hold_mph` (the speed the car had) until a pedal is touched, so
    /// that handing the car over never slows it by itself.
    pub fn disengage(&mut self, hold_mph: Option<f64>) -> Vec<LinkCommand> {
        self.mode = Mode::Manual;
        self.intervention_t = None;
        let mut out = vec![LinkCommand::DriveBy(DrivenBy::Expert)];
        out.extend(self.set_hold(hold_mph.and_then(speed_worth_holding)));
        out
    }

    /// The expert's own cruise at `now`: holds `mph` (or lets go when a speed is held already).
    /// Holding takes the feet off the pedals.
    pub fn toggle_hold(&mut self, mph: f64, now: f64) -> Option<LinkCommand> {
        let next = if self.hold_mph.is_some() { None } else { speed_worth_holding(mph) };
        if next.is_some() {
            self.keyboard.release_pedals(now);
        }
        self.set_hold(next)
    }

    fn set_hold(&mut self, mph: Option<f64>) -> Option<LinkCommand> {
        (self.hold_mph != mph).then(|| {
            self.hold_mph = mph;
            LinkCommand::HoldSpeed(mph)
        })
    }

    /// Ends an intervention: the model drives again.
    pub fn hand_back(&mut self, now: f64) -> Vec<LinkCommand> {
        if self.mode != Mode::Intervening {
            return Vec::new();
        }
        self.engage(now)
    }
}
