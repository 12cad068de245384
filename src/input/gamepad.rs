//! Gamepads: the names keymaps use for buttons and axes, the shaping of raw axis values
//! (deadzone, saturation, expo, invert), and the gilrs thread that reports pad events.
//!
//! The thread only reports raw values; shaping happens in the app state so the calibration view
//! can show raw against shaped, and so it is unit-testable without a pad. gilrs reports hot-plug
//! as `Connected` / `Disconnected` events, which pass straight through.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// A gamepad button, by position (south = A on Xbox, cross on `PlayStation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PadButton {
    /// A / cross.
    South,
    /// B / circle.
    East,
    /// X / square.
    West,
    /// Y / triangle.
    North,
    /// Left bumper (LB / L1).
    LeftBumper,
    /// Right bumper (RB / R1).
    RightBumper,
    /// Left trigger as a button (LT / L2).
    LeftTrigger,
    /// Right trigger as a button (RT / R2).
    RightTrigger,
    /// Back / share / select.
    Select,
    /// Start / options.
    Start,
    /// Guide / PS.
    Mode,
    /// Left stick click.
    LeftThumb,
    /// Right stick click.
    RightThumb,
    /// D-pad up.
    DPadUp,
    /// D-pad down.
    DPadDown,
    /// D-pad left.
    DPadLeft,
    /// D-pad right.
    DPadRight,
}

impl PadButton {
    /// Keymap spellings: position names, Xbox labels and `PlayStation` labels.
    pub fn parse(name: &str) -> Option<Self> {
        use PadButton as B;
        Some(match name.to_ascii_lowercase().as_str() {
            "south" | "a" | "cross" => B::South,
            "east" | "b" | "circle" => B::East,
            "west" | "x" | "square" => B::West,
            "north" | "y" | "triangle" => B::North,
            "left_bumper" | "lb" | "l1" => B::LeftBumper,
            "right_bumper" | "rb" | "r1" => B::RightBumper,
            "left_trigger" | "lt" | "l2" => B::LeftTrigger,
            "right_trigger" | "rt" | "r2" => B::RightTrigger,
            "select" | "back" | "share" | "view" => B::Select,
            "start" | "options" | "menu" => B::Start,
            "mode" | "guide" | "ps" | "home" => B::Mode,
            "left_thumb" | "ls" | "l3" => B::LeftThumb,
            "right_thumb" | "rs" | "r3" => B::RightThumb,
            "dpad_up" => B::DPadUp,
            "dpad_down" => B::DPadDown,
            "dpad_left" => B::DPadLeft,
            "dpad_right" => B::DPadRight,
            _ => return None,
        })
    }
}

/// An analog input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PadAxis {
    /// Left stick, horizontal (`-1` left).
    LeftStickX,
    /// Left stick, vertical (`1` up).
    LeftStickY,
    /// Right stick, horizontal.
    RightStickX,
    /// Right stick, vertical.
    RightStickY,
    /// Left analog trigger, `0..1`.
    LeftTrigger,
    /// Right analog trigger, `0..1`.
    RightTrigger,
}

impl PadAxis {
    /// Keymap spellings.
    pub fn parse(name: &str) -> Option<Self> {
        Some(match name.to_ascii_lowercase().as_str() {
            "left_stick_x" => Self::LeftStickX,
            "left_stick_y" => Self::LeftStickY,
            "right_stick_x" => Self::RightStickX,
            "right_stick_y" => Self::RightStickY,
            "left_trigger" | "lt" | "l2" => Self::LeftTrigger,
            "right_trigger" | "rt" | "r2" => Self::RightTrigger,
            _ => return None,
        })
    }

    /// The keymap name.
    pub fn name(self) -> &'static str {
        match self {
            Self::LeftStickX => "left_stick_x",
            Self::LeftStickY => "left_stick_y",
            Self::RightStickX => "right_stick_x",
            Self::RightStickY => "right_stick_y",
            Self::LeftTrigger => "left_trigger",
            Self::RightTrigger => "right_trigger",
        }
    }
}

/// How a raw axis value becomes a control value.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AxisShaping {
    /// Raw magnitudes below this read as zero (stick drift).
    pub deadzone: f64,
    /// The raw magnitude that gives full output (worn sticks never reach 1.0).
    pub saturation: f64,
    /// `0` linear .. `1` cubic: finer control near center, full lock still reachable.
    pub expo: f64,
    /// Negate the raw value.
    pub invert: bool,
}

impl Default for AxisShaping {
    fn default() -> Self {
        Self { deadzone: 0.08, saturation: 0.98, expo: 0.3, invert: false }
    }
}

impl AxisShaping {
    /// The control value for a raw reading (sign kept, magnitude shaped, result in `-1..1`).
    pub fn shape(&self, raw: f64) -> f64 {
        let raw = if raw.is_nan() {
            0.0
        } else if self.invert {
            -raw
        } else {
            raw
        };
        let magnitude = raw.abs();
        if magnitude <= self.deadzone {
            return 0.0;
        }
        let span = (self.saturation - self.deadzone).max(1e-6);
        let x = ((magnitude - self.deadzone) / span).min(1.0);
        let y = (1.0 - self.expo) * x + self.expo * x * x * x;
        y.copysign(raw)
    }

    /// Checks the ranges; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        if !(0.0..0.9).contains(&self.deadzone) {
            return Err(format!("deadzone {} is outside 0..0.9", self.deadzone));
        }
        if !(self.saturation > self.deadzone && self.saturation <= 1.0) {
            return Err(format!("saturation {} must lie in (deadzone, 1]", self.saturation));
        }
        if !(0.0..=1.0).contains(&self.expo) {
            return Err(format!("expo {} is outside 0..1", self.expo));
        }
        Ok(())
    }
}

/// What the gamepad thread reports.
#[derive(Debug, Clone, PartialEq)]
pub enum PadEvent {
    /// A pad was plugged in (or was there at start).
    Connected {
        /// gilrs id.
        id: usize,
        /// Its name.
        name: String,
    },
    /// A pad went away.
    Disconnected {
        /// gilrs id.
        id: usize,
    },
    /// An axis moved (raw value).
    Axis {
        /// gilrs id.
        id: usize,
        /// Which.
        axis: PadAxis,
        /// Raw, `-1..1` for sticks, `0..1` for triggers.
        value: f64,
    },
    /// A button went down or up.
    Button {
        /// gilrs id.
        id: usize,
        /// Which.
        button: PadButton,
        /// Down.
        pressed: bool,
    },
    /// Gamepad support could not start (no udev, no permission); keyboard still works.
    Unavailable(String),
}

/// Starts the "gamepad" thread; it runs until `stop` is set.
pub fn spawn(
    mut sink: impl FnMut(PadEvent) + Send + 'static,
    stop: Arc<AtomicBool>,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new().name("gamepad".into()).spawn(move || {
        let mut gilrs = match gilrs::Gilrs::new() {
            Ok(g) => g,
            Err(e) => {
                sink(PadEvent::Unavailable(format!("gamepads unavailable: {e}")));
                return;
            }
        };
        for (id, pad) in gilrs.gamepads() {
            sink(PadEvent::Connected { id: id.into(), name: pad.name().to_owned() });
        }
        while !stop.load(Ordering::Relaxed) {
            while let Some(event) = gilrs.next_event_blocking(Some(Duration::from_millis(100))) {
                let id: usize = event.id.into();
                let name = gilrs.gamepad(event.id).name().to_owned();
                if let Some(e) = translate(id, event.event, name) {
                    sink(e);
                }
                if stop.load(Ordering::Relaxed) {
                    return;
                }
            }
        }
    })
}

fn translate(id: usize, event: gilrs::EventType, name: String) -> Option<PadEvent> {
    use gilrs::{Axis, Button, EventType as E};
    let button = |b: Button| {
        Some(match b {
            Button::South => PadButton::South,
            Button::East => PadButton::East,
            Button::West => PadButton::West,
            Button::North => PadButton::North,
            Button::LeftTrigger => PadButton::LeftBumper,
            Button::RightTrigger => PadButton::RightBumper,
            Button::LeftTrigger2 => PadButton::LeftTrigger,
            Button::RightTrigger2 => PadButton::RightTrigger,
            Button::Select => PadButton::Select,
            Button::Start => PadButton::Start,
            Button::Mode => PadButton::Mode,
            Button::LeftThumb => PadButton::LeftThumb,
            Button::RightThumb => PadButton::RightThumb,
            Button::DPadUp => PadButton::DPadUp,
            Button::DPadDown => PadButton::DPadDown,
            Button::DPadLeft => PadButton::DPadLeft,
            Button::DPadRight => PadButton::DPadRight,
            _ => return None,
        })
    };
    Some(match event {
        E::Connected => PadEvent::Connected { id, name },
        E::Disconnected => PadEvent::Disconnected { id },
        E::ButtonPressed(b, _) => PadEvent::Button { id, button: button(b)?, pressed: true },
        E::ButtonReleased(b, _) => PadEvent::Button { id, button: button(b)?, pressed: false },
        // Analog triggers report their travel as a button value.
        E::ButtonChanged(Button::LeftTrigger2, v, _) => {
            PadEvent::Axis { id, axis: PadAxis::LeftTrigger, value: f64::from(v) }
        }
        E::ButtonChanged(Button::RightTrigger2, v, _) => {
            PadEvent::Axis { id, axis: PadAxis::RightTrigger, value: f64::from(v) }
        }
        E::AxisChanged(axis, v, _) => {
            let (axis, value) = match axis {
                Axis::LeftStickX => (PadAxis::LeftStickX, f64::from(v)),
                Axis::LeftStickY => (PadAxis::LeftStickY, f64::from(v)),
                Axis::RightStickX => (PadAxis::RightStickX, f64::from(v)),
                Axis::RightStickY => (PadAxis::RightStickY, f64::from(v)),
                // Pads that expose triggers as Z axes report -1 released .. 1 pulled.
                Axis::LeftZ => (PadAxis::LeftTrigger, f64::midpoint(f64::from(v), 1.0)),
                Axis::RightZ => (PadAxis::RightTrigger, f64::midpoint(f64::from(v), 1.0)),
                _ => return None,
            };
            PadEvent::Axis { id, axis, value }
        }
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shaping_has_a_deadzone_saturates_and_keeps_the_sign() {
        let s = AxisShaping { deadzone: 0.1, saturation: 0.9, expo: 0.0, invert: false };
        assert_eq!(s.shape(0.05), 0.0);
        assert_eq!(s.shape(-0.1), 0.0);
        assert!((s.shape(0.5) - 0.5).abs() < 1e-12);
        assert_eq!(s.shape(0.95), 1.0);
        assert_eq!(s.shape(-1.0), -1.0);
        let inverted = AxisShaping { invert: true, ..s };
        assert_eq!(inverted.shape(-0.95), 1.0);
        assert_eq!(s.shape(f64::NAN), 0.0);
    }

    #[test]
    fn expo_softens_the_center_but_reaches_full_lock() {
        let linear = AxisShaping { expo: 0.0, ..AxisShaping::default() };
        let curved = AxisShaping { expo: 0.8, ..AxisShaping::default() };
        assert!(curved.shape(0.3) < linear.shape(0.3) * 0.7);
        assert_eq!(curved.shape(1.0), 1.0);
        assert!(AxisShaping { expo: 1.5, ..curved }.validate().unwrap_err().contains("expo"));
    }

    #[test]
    fn both_labelings_name_the_same_buttons() {
        assert_eq!(PadButton::parse("a"), PadButton::parse("cross"));
        assert_eq!(PadButton::parse("rb"), Some(PadButton::RightBumper));
        assert_eq!(PadButton::parse("r1"), Some(PadButton::RightBumper));
        assert_eq!(PadButton::parse("turbo"), None);
    }
}
