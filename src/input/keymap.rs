//! Keymaps: TOML files that bind keys and pad buttons to [`Action`]s, pick the pad's axes, and
//! set the shaping of every analog input.
//!
//! Layers stack: `keymaps/default.toml` (compiled in), then a preset by name (`wasd`, `xbox`,
//! `playstation`, also compiled in), then the user's config file, then `--keymap FILE`. Each
//! layer rebinds only what it names; `key = "none"` removes a binding. Every layer is checked on
//! its own, so an error names the file and line it came from.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub use super::bindings::{DrivingConfig, Keymap, KeymapError, PadAxes};
use super::gamepad::{AxisShaping, PadAxis};
use super::keymap_file::Layer;

/// The presets shipped in `keymaps/`, by name.
pub const PRESETS: &[(&str, &str)] = &[
    ("default", include_str!("../../keymaps/default.toml")),
    ("wasd", include_str!("../../keymaps/wasd.toml")),
    ("xbox", include_str!("../../keymaps/xbox.toml")),
    ("playstation", include_str!("../../keymaps/playstation.toml")),
];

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
            picker_keys: BTreeMap::new(),
            history_keys: BTreeMap::new(),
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
