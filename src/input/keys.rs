//! Key chords as keymap files spell them (`"up"`, `"w"`, `"ctrl-c"`, `"space"`, `"?"`) and as
//! crossterm reports them, normalised so that both sides compare equal.
//!
//! Characters carry their own case, so Shift is dropped from character keys (terminals disagree
//! on whether `?` arrives with Shift); Ctrl and Alt are kept.

use std::fmt;

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

/// A key plus the modifiers that matter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct KeyChord {
    /// The key, as a name (`Named`) or a character.
    pub key: Key,
    /// Ctrl held.
    pub ctrl: bool,
    /// Alt held.
    pub alt: bool,
}

/// A key without modifiers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Key {
    /// A printable character (lower or upper case as typed).
    Char(char),
    /// A named key.
    Named(NamedKey),
    /// Function key F1..F24.
    F(u8),
}

macro_rules! named_keys {
    ($($variant:ident = $name:literal => $code:ident,)*) => {
        /// Keys with names rather than characters.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum NamedKey { $(#[doc = $name] $variant,)* }

        impl NamedKey {
            const ALL: &'static [NamedKey] = &[$(NamedKey::$variant,)*];

            fn name(self) -> &'static str {
                match self { $(NamedKey::$variant => $name,)* }
            }

            fn from_code(code: KeyCode) -> Option<Self> {
                match code { $(KeyCode::$code => Some(NamedKey::$variant),)* _ => None }
            }
        }
    };
}

named_keys! {
    Up = "up" => Up,
    Down = "down" => Down,
    Left = "left" => Left,
    Right = "right" => Right,
    Enter = "enter" => Enter,
    Esc = "esc" => Esc,
    Tab = "tab" => Tab,
    Backspace = "backspace" => Backspace,
    Delete = "delete" => Delete,
    Insert = "insert" => Insert,
    Home = "home" => Home,
    End = "end" => End,
    PageUp = "pageup" => PageUp,
    PageDown = "pagedown" => PageDown,
}

impl KeyChord {
    /// The chord of a crossterm key event, or `None` for keys no keymap can name.
    pub fn from_event(event: &KeyEvent) -> Option<Self> {
        let key = match event.code {
            KeyCode::Char(' ') => Key::Char(' '),
            KeyCode::Char(c) => Key::Char(c),
            KeyCode::F(n) => Key::F(n),
            KeyCode::BackTab => Key::Named(NamedKey::Tab),
            code => Key::Named(NamedKey::from_code(code)?),
        };
        let m = event.modifiers;
        let mut chord = Self {
            key,
            ctrl: m.contains(KeyModifiers::CONTROL),
            alt: m.contains(KeyModifiers::ALT),
        };
        // Ctrl+letter arrives as the letter; with Shift some terminals send it upper case.
        if chord.ctrl
            && let Key::Char(c) = chord.key
        {
            chord.key = Key::Char(c.to_ascii_lowercase());
        }
        Some(chord)
    }

    /// Parses a keymap spelling: `"w"`, `"W"`, `"up"`, `"space"`, `"f5"`, `"ctrl-c"`, `"alt-x"`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut rest = text;
        let (mut ctrl, mut alt) = (false, false);
        loop {
            let lower = rest.to_ascii_lowercase();
            if rest.len() > 1 && (lower.starts_with("ctrl-") || lower.starts_with("ctrl+")) {
                ctrl = true;
                rest = &rest[5..];
            } else if rest.len() > 1 && (lower.starts_with("alt-") || lower.starts_with("alt+")) {
                alt = true;
                rest = &rest[4..];
            } else {
                break;
            }
        }
        let lower = rest.to_ascii_lowercase();
        let mut chars = rest.chars();
        let key = match (chars.next(), chars.next()) {
            (Some(c), None) if !c.is_control() => {
                Key::Char(if ctrl { c.to_ascii_lowercase() } else { c })
            }
            _ if lower == "space" => Key::Char(' '),
            _ if lower.starts_with('f')
                && lower[1..].parse::<u8>().is_ok_and(|n| (1..=24).contains(&n)) =>
            {
                Key::F(lower[1..].parse().unwrap_or(1))
            }
            _ => Key::Named(
                NamedKey::ALL
                    .iter()
                    .copied()
                    .find(|k| k.name() == lower)
                    .ok_or_else(|| format!("unknown key `{text}`"))?,
            ),
        };
        Ok(Self { key, ctrl, alt })
    }
}

impl fmt::Display for KeyChord {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.ctrl {
            f.write_str("ctrl-")?;
        }
        if self.alt {
            f.write_str("alt-")?;
        }
        match self.key {
            Key::Char(' ') => f.write_str("space"),
            Key::Char(c) => write!(f, "{c}"),
            Key::Named(n) => f.write_str(n.name()),
            Key::F(n) => write!(f, "f{n}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spellings_parse_and_print_back() {
        for text in ["w", "W", "up", "space", "f5", "ctrl-c", "alt-x", "?", "+", "-", "pageup"] {
            let chord = KeyChord::parse(text).unwrap();
            assert_eq!(chord.to_string(), text);
        }
        assert_eq!(KeyChord::parse("Ctrl+C").unwrap().to_string(), "ctrl-c");
        assert!(KeyChord::parse("hyper").unwrap_err().contains("`hyper`"));
        assert!(KeyChord::parse("f99").is_err());
    }

    #[test]
    fn events_normalise_to_the_parsed_chord() {
        let ev = |code, m| KeyChord::from_event(&KeyEvent::new(code, m)).unwrap();
        assert_eq!(ev(KeyCode::Char('?'), KeyModifiers::SHIFT), KeyChord::parse("?").unwrap());
        assert_eq!(
            ev(KeyCode::Char('C'), KeyModifiers::CONTROL | KeyModifiers::SHIFT),
            KeyChord::parse("ctrl-c").unwrap()
        );
        assert_eq!(ev(KeyCode::Up, KeyModifiers::NONE), KeyChord::parse("up").unwrap());
        assert_eq!(ev(KeyCode::Char(' '), KeyModifiers::NONE), KeyChord::parse("space").unwrap());
    }
}
