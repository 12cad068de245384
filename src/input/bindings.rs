//! A resolved keymap: every section's key bindings, the pad's buttons and axes, the shaping
//! of each analog input and the driving ramps; and the error that names the file and line of a
//! binding that cannot be used. How the layers are found and stacked is in
//! [`keymap`](super::keymap).

use std::collections::BTreeMap;

use super::action::Action;
use super::gamepad::{AxisShaping, PadAxis, PadButton};
use super::keys::KeyChord;

/// A keymap that cannot be used; the message names the file and line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{origin}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct KeymapError {
    /// The file (or `preset NAME`).
    pub origin: String,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

/// Keyboard ramps and the takeover rules.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DrivingConfig {
    /// Steering change per second while a steer key is held (full lock = 1).
    pub steer_rate: f64,
    /// Steering change per second back toward center when no steer key is held.
    pub steer_return_rate: f64,
    /// Without release events: the steering one tap of a steer key adds (full lock = 1).
    pub tap_steer: f64,
    /// Throttle rise per second while held.
    pub throttle_rate: f64,
    /// Throttle fall per second once released.
    pub throttle_release_rate: f64,
    /// Brake rise per second while held.
    pub brake_rate: f64,
    /// Brake fall per second once released.
    pub brake_release_rate: f64,
    /// Without release events: how long one press counts as held (covers the repeat delay).
    pub first_hold_s: f64,
    /// Without release events: how long each auto-repeat extends the hold.
    pub repeat_hold_s: f64,
    /// Expert input magnitude that takes over from the model.
    pub takeover_threshold: f64,
    /// Quiet seconds after which an intervention hands back (0: only by key).
    pub hand_back_quiet_s: f64,
}

impl Default for DrivingConfig {
    fn default() -> Self {
        Self {
            steer_rate: 0.5,
            steer_return_rate: 1.0,
            tap_steer: 0.02,
            throttle_rate: 1.5,
            throttle_release_rate: 3.0,
            brake_rate: 5.0,
            brake_release_rate: 6.0,
            first_hold_s: 0.55,
            repeat_hold_s: 0.12,
            takeover_threshold: 0.15,
            hand_back_quiet_s: 2.0,
        }
    }
}

/// Which pad axes drive, and how each is shaped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PadAxes {
    /// The steering axis.
    pub steering: PadAxis,
    /// The throttle axis.
    pub throttle: PadAxis,
    /// The brake axis.
    pub brake: PadAxis,
    /// Shaping of steering.
    pub steering_shaping: AxisShaping,
    /// Shaping of throttle.
    pub throttle_shaping: AxisShaping,
    /// Shaping of brake.
    pub brake_shaping: AxisShaping,
}

/// A resolved keymap.
#[derive(Debug, Clone, PartialEq)]
pub struct Keymap {
    /// The layers it was built from, for the help overlay.
    pub sources: Vec<String>,
    /// Keyboard bindings of the drive screen.
    pub keys: BTreeMap<KeyChord, Action>,
    /// Keyboard bindings of the review screen.
    pub review_keys: BTreeMap<KeyChord, Action>,
    /// Keyboard bindings of the train screen.
    pub train_keys: BTreeMap<KeyChord, Action>,
    /// Keyboard bindings of the session picker.
    pub picker_keys: BTreeMap<KeyChord, Action>,
    /// Keyboard bindings of the history screen.
    pub history_keys: BTreeMap<KeyChord, Action>,
    /// Pad button bindings.
    pub buttons: BTreeMap<PadButton, Action>,
    /// Pad axes.
    pub axes: PadAxes,
    /// Ramps and takeover.
    pub driving: DrivingConfig,
}

impl Keymap {
    /// The drive screen's keys and the pad buttons bound to `action`, for the help overlay.
    pub fn bindings_of(&self, action: Action) -> (Vec<String>, Vec<String>) {
        self.bindings_in(&self.keys, action)
    }

    /// The train screen's keys bound to `action`.
    pub fn train_bindings_of(&self, action: Action) -> Vec<String> {
        keys_bound(&self.train_keys, action)
    }

    /// The review screen's keys bound to `action`.
    pub fn review_bindings_of(&self, action: Action) -> Vec<String> {
        keys_bound(&self.review_keys, action)
    }

    /// The session picker's keys bound to `action`.
    pub fn picker_bindings_of(&self, action: Action) -> Vec<String> {
        keys_bound(&self.picker_keys, action)
    }

    /// The history screen's keys bound to `action`.
    pub fn history_bindings_of(&self, action: Action) -> Vec<String> {
        keys_bound(&self.history_keys, action)
    }

    fn bindings_in(
        &self,
        keys: &BTreeMap<KeyChord, Action>,
        action: Action,
    ) -> (Vec<String>, Vec<String>) {
        let keys = keys.iter().filter(|(_, a)| **a == action).map(|(k, _)| k.to_string());
        let buttons =
            self.buttons.iter().filter(|(_, a)| **a == action).map(|(b, _)| format!("{b:?}"));
        (keys.collect(), buttons.collect())
    }
}

fn keys_bound(keys: &BTreeMap<KeyChord, Action>, action: Action) -> Vec<String> {
    keys.iter().filter(|(_, a)| **a == action).map(|(k, _)| k.to_string()).collect()
}
