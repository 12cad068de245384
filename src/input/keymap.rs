//! Keymaps: TOML files that bind keys and pad buttons to [`Action`]s, pick the pad's axes, and
//! set the shaping of every analog input.
//!
//! Layers stack: `keymaps/default.toml` (compiled in), then a preset by name (`wasd`, `xbox`,
//! `playstation`, also compiled in), then the user's config file, then `--keymap FILE`. Each
//! layer rebinds only what it names; `key = "none"` removes a binding. Every layer is checked on
//! its own, so an error names the file and line it came from.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::action::Action;
use super::gamepad::{AxisShaping, PadAxis, PadButton};
use super::keymap_file::Layer;
use super::keys::KeyChord;

/// The presets shipped in `keymaps/`, by name.
pub const PRESETS: &[(&str, &str)] = &[
    ("default", include_str!("../../keymaps/default.toml")),
    ("wasd", include_str!("../../keymaps/wasd.toml")),
    ("xbox", include_str!("../../keymaps/xbox.toml")),
    ("playstation", include_str!("../../keymaps/playstation.toml")),
];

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
    /// Pad button bindings.
    pub buttons: BTreeMap<PadButton, Action>,
    /// Pad axes.
    pub axes: PadAxes,
    /// Ramps and takeover.
    pub driving: DrivingConfig,
}

/// Where the layers come from.
#[derive(Debug, Clone, Default)]
pub struct KeymapChoice {
    /// `--keymap`: a preset name or a file.
    pub keymap: Option<String>,
    /// The user's config file, if it exists (see [`user_config_file`]).
    pub user_file: Option<PathBuf>,
}

/// `$XDG_CONFIG_HOME/pitwall/keymap.toml`, else `~/.config/pitwall/keymap.toml`.
pub fn user_config_file() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_CONFIG_HOME")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))?;
    Some(base.join("pitwall").join("keymap.toml"))
}

impl Keymap {
    /// The compiled-in default keymap.
    ///
    /// # Panics
    /// Never: a test parses the shipped file.
    pub fn default_keymap() -> Self {
        Self::resolve(&KeymapChoice::default()).expect("the shipped default keymap is valid")
    }

    /// The keymap a screen uses: `--keymap` (a preset or a file) over the user's config file
    /// when it exists.
    pub fn for_user(keymap: Option<String>) -> Result<Self, KeymapError> {
        let user_file = user_config_file().filter(|p| p.exists());
        Self::resolve(&KeymapChoice { keymap, user_file })
    }

    /// Stacks default, preset, user file and `--keymap` file.
    pub fn resolve(choice: &KeymapChoice) -> Result<Self, KeymapError> {
        let mut layers = vec![preset("default")?];
        let mut files = Vec::new();
        if let Some(path) = &choice.user_file {
            files.push(read_layer(path)?);
        }
        match choice.keymap.as_deref() {
            Some(name) if PRESETS.iter().any(|(n, _)| *n == name) && name != "default" => {
                layers.push(preset(name)?);
            }
            Some("default") | None => {}
            Some(file) => files.push(read_layer(Path::new(file))?),
        }
        for file in files {
            if let Some((name, line)) = file.preset.clone() {
                if !PRESETS.iter().any(|(n, _)| *n == name) {
                    return Err(file.error(Some(line), format!("unknown preset `{name}`")));
                }
                if name != "default" && !layers.iter().any(|l| l.origin == format!("preset {name}"))
                {
                    layers.push(preset(&name)?);
                }
            }
            layers.push(file);
        }
        let mut map = Self {
            sources: Vec::new(),
            keys: BTreeMap::new(),
            review_keys: BTreeMap::new(),
            train_keys: BTreeMap::new(),
            buttons: BTreeMap::new(),
            axes: PadAxes {
                steering: PadAxis::LeftStickX,
                throttle: PadAxis::RightTrigger,
                brake: PadAxis::LeftTrigger,
                steering_shaping: AxisShaping::default(),
                throttle_shaping: AxisShaping::default(),
                brake_shaping: AxisShaping::default(),
            },
            driving: DrivingConfig::default(),
        };
        for layer in layers {
            layer.apply(&mut map)?;
        }
        Ok(map)
    }

    /// The drive screen's keys and the pad buttons bound to `action`, for the help overlay.
    pub fn bindings_of(&self, action: Action) -> (Vec<String>, Vec<String>) {
        self.bindings_in(&self.keys, action)
    }

    /// The train screen's keys bound to `action`.
    pub fn train_bindings_of(&self, action: Action) -> Vec<String> {
        self.train_keys.iter().filter(|(_, a)| **a == action).map(|(k, _)| k.to_string()).collect()
    }

    /// The review screen's keys bound to `action`.
    pub fn review_bindings_of(&self, action: Action) -> Vec<String> {
        self.review_keys.iter().filter(|(_, a)| **a == action).map(|(k, _)| k.to_string()).collect()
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

fn preset(name: &str) -> Result<Layer, KeymapError> {
    let text = PRESETS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t).unwrap_or_default();
    Layer::parse(text, format!("preset {name}"))
}

fn read_layer(path: &Path) -> Result<Layer, KeymapError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| KeymapError {
        origin: origin.clone(),
        line: None,
        message: if e.kind() == std::io::ErrorKind::NotFound {
            let presets: Vec<&str> = PRESETS.iter().map(|(n, _)| *n).collect();
            format!("no such file, and not a preset ({})", presets.join(", "))
        } else {
            e.to_string()
        },
    })?;
    Layer::parse(&text, origin)
}
