//! One keymap file, parsed and checked on its own (so errors name its lines), then merged
//! onto the keymap built so far.

use std::collections::BTreeMap;

use super::action::Action;
use super::bindings::{Keymap, KeymapError};
use super::gamepad::{AxisShaping, PadAxis, PadButton};
use super::keys::KeyChord;

/// One file, checked, not yet merged.
pub(super) struct Layer {
    pub(super) origin: String,
    text: String,
    pub(super) preset: Option<(String, usize)>,
    table: toml::Table,
}

impl Layer {
    pub(super) fn parse(text: &str, origin: String) -> Result<Self, KeymapError> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| KeymapError {
            origin: origin.clone(),
            line: e.span().map(|s| line_at(text, s.start)),
            message: e.message().to_owned(),
        })?;
        let mut layer = Self { origin, text: text.to_owned(), preset: None, table };
        for key in layer.table.keys() {
            if !matches!(
                key.as_str(),
                "preset"
                    | "keyboard"
                    | "review"
                    | "train"
                    | "picker"
                    | "history"
                    | "gamepad"
                    | "driving"
            ) {
                return Err(layer.error(
                    layer.find_header(key).or_else(|| layer.find("", key)),
                    format!("unknown section `{key}`"),
                ));
            }
        }
        if let Some(p) = layer.table.get("preset") {
            let line = layer.find("", "preset").unwrap_or(1);
            let name = p
                .as_str()
                .ok_or_else(|| layer.error(Some(line), "preset must be a string".into()))?;
            layer.preset = Some((name.to_owned(), line));
        }
        Ok(layer)
    }

    pub(super) fn error(&self, line: Option<usize>, message: String) -> KeymapError {
        KeymapError { origin: self.origin.clone(), line, message }
    }

    /// The line of `key` in section `[section]` (`""` for the top level).
    fn find(&self, section: &str, key: &str) -> Option<usize> {
        let mut current = String::new();
        for (i, raw) in self.text.lines().enumerate() {
            let line = raw.trim();
            if line.starts_with('[') {
                line.trim_matches(|c| c == '[' || c == ']').trim().clone_into(&mut current);
            } else if current == section
                && let Some((k, _)) = line.split_once('=')
                && k.trim().trim_matches('"').trim_matches('\'') == key
            {
                return Some(i + 1);
            }
        }
        None
    }

    fn table<'a>(
        &'a self,
        value: &'a toml::Value,
        section: &str,
    ) -> Result<&'a toml::Table, KeymapError> {
        value.as_table().ok_or_else(|| {
            self.error(self.find("", section), format!("`{section}` must be a table"))
        })
    }

    fn action(
        &self,
        section: &str,
        key: &str,
        value: &toml::Value,
    ) -> Result<Option<Action>, KeymapError> {
        let line = self.find(section, key);
        let name = value
            .as_str()
            .ok_or_else(|| self.error(line, format!("`{key}` must name an action in quotes")))?;
        if name == "none" {
            return Ok(None);
        }
        name.parse().map(Some).map_err(|e| self.error(line, format!("`{key}`: {e}")))
    }

    pub(super) fn apply(self, map: &mut Keymap) -> Result<(), KeymapError> {
        map.sources.push(self.origin.clone());
        for section in ["keyboard", "review", "train", "picker", "history"] {
            if let Some(table) = self.table.get(section) {
                let keys = match section {
                    "keyboard" => &mut map.keys,
                    "review" => &mut map.review_keys,
                    "train" => &mut map.train_keys,
                    "picker" => &mut map.picker_keys,
                    _ => &mut map.history_keys,
                };
                self.apply_keys(section, self.table(table, section)?, keys)?;
            }
        }
        if let Some(gamepad) = self.table.get("gamepad") {
            self.apply_gamepad(self.table(gamepad, "gamepad")?, map)?;
        }
        if let Some(driving) = self.table.get("driving") {
            map.driving = self.overlay("driving", driving, map.driving)?;
        }
        Ok(())
    }

    fn apply_keys(
        &self,
        section: &str,
        table: &toml::Table,
        keys: &mut BTreeMap<KeyChord, Action>,
    ) -> Result<(), KeymapError> {
        let mut seen: BTreeMap<KeyChord, (String, usize)> = BTreeMap::new();
        for (key, value) in self.in_file_order(section, table) {
            let line = self.find(section, key);
            let chord = KeyChord::parse(key).map_err(|m| self.error(line, m))?;
            if let Some((other, other_line)) = seen.get(&chord) {
                return Err(self.error(
                    line,
                    format!(
                        "`{key}` is the same key as `{other}` (line {other_line}), bound twice"
                    ),
                ));
            }
            seen.insert(chord, (key.clone(), line.unwrap_or(0)));
            match self.action(section, key, value)? {
                Some(a) => keys.insert(chord, a),
                None => keys.remove(&chord),
            };
        }
        Ok(())
    }

    fn apply_gamepad(&self, pad: &toml::Table, map: &mut Keymap) -> Result<(), KeymapError> {
        for (key, value) in pad {
            let line = self.find("gamepad", key);
            match key.as_str() {
                "steering" | "throttle" | "brake" => {
                    let axis = value.as_str().and_then(PadAxis::parse).ok_or_else(|| {
                        self.error(line, format!("`{key}`: unknown axis {value}"))
                    })?;
                    match key.as_str() {
                        "steering" => map.axes.steering = axis,
                        "throttle" => map.axes.throttle = axis,
                        _ => map.axes.brake = axis,
                    }
                }
                "buttons" => {
                    let mut seen = BTreeMap::new();
                    for (name, action) in
                        self.in_file_order("gamepad.buttons", self.table(value, "gamepad.buttons")?)
                    {
                        let line = self.find("gamepad.buttons", name);
                        let button = PadButton::parse(name)
                            .ok_or_else(|| self.error(line, format!("unknown button `{name}`")))?;
                        if let Some(other) = seen.insert(button, name.clone()) {
                            return Err(self.error(
                                line,
                                format!("`{name}` is the same button as `{other}`, bound twice"),
                            ));
                        }
                        match self.action("gamepad.buttons", name, action)? {
                            Some(a) => map.buttons.insert(button, a),
                            None => map.buttons.remove(&button),
                        };
                    }
                }
                "shaping" => {
                    for (axis, shaping) in self.table(value, "gamepad.shaping")? {
                        let section = format!("gamepad.shaping.{axis}");
                        let slot = match axis.as_str() {
                            "steering" => &mut map.axes.steering_shaping,
                            "throttle" => &mut map.axes.throttle_shaping,
                            "brake" => &mut map.axes.brake_shaping,
                            _ => {
                                return Err(self.error(
                                    self.find("gamepad.shaping", axis).or(line),
                                    format!(
                                        "unknown shaping `{axis}` (steering, throttle or brake)"
                                    ),
                                ));
                            }
                        };
                        let shaped: AxisShaping = self.overlay(&section, shaping, *slot)?;
                        shaped.validate().map_err(|m| {
                            self.error(
                                self.find_header(&section).or(line),
                                format!("[{section}] {m}"),
                            )
                        })?;
                        *slot = shaped;
                    }
                }
                _ => return Err(self.error(line, format!("unknown gamepad field `{key}`"))),
            }
        }
        Ok(())
    }

    /// Overlays the fields of `value` on `base` (a serde struct with defaults).
    fn overlay<T>(&self, section: &str, value: &toml::Value, base: T) -> Result<T, KeymapError>
    where
        T: serde::de::DeserializeOwned + serde::Serialize + Copy,
    {
        let mut merged = match toml::Value::try_from(base) {
            Ok(toml::Value::Table(t)) => t,
            _ => toml::Table::new(),
        };
        for (k, v) in self.table(value, section)? {
            merged.insert(k.clone(), v.clone());
        }
        toml::Value::Table(merged).try_into().map_err(|e: toml::de::Error| {
            let named =
                e.message().split("unknown field `").nth(1).and_then(|r| r.split('`').next());
            let field = named.map(str::to_owned).or_else(|| {
                value
                    .as_table()
                    .and_then(|t| t.keys().find(|k| e.message().contains(k.as_str())).cloned())
            });
            let line =
                field.and_then(|f| self.find(section, &f)).or_else(|| self.find_header(section));
            self.error(line, format!("[{section}] {}", e.message()))
        })
    }

    /// A table's entries in the order the file has them (toml tables iterate sorted), so a
    /// duplicate is reported at its second line.
    fn in_file_order<'a>(
        &self,
        section: &str,
        table: &'a toml::Table,
    ) -> Vec<(&'a String, &'a toml::Value)> {
        let mut entries: Vec<_> = table.iter().collect();
        entries.sort_by_key(|(k, _)| self.find(section, k));
        entries
    }

    fn find_header(&self, section: &str) -> Option<usize> {
        let header = format!("[{section}]");
        self.text.lines().position(|l| l.trim() == header).map(|i| i + 1)
    }
}

fn line_at(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].bytes().filter(|&b| b == b'\n').count() + 1
}
