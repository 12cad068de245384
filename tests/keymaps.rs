//! Keymaps: every shipped preset parses, overlays rebind only what they name, and each broken
//! fixture fails with a message naming the file, the line and the bad key.

use std::path::Path;

use pitwall::input::gamepad::{PadAxis, PadButton};
use pitwall::input::keymap::PRESETS;
use pitwall::input::keys::KeyChord;
use pitwall::input::{Action, Keymap, KeymapChoice};

fn fixture(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/keymaps")
        .join(name)
        .display()
        .to_string()
}

fn resolve(keymap: &str) -> Result<Keymap, String> {
    Keymap::resolve(&KeymapChoice { keymap: Some(keymap.into()), user_file: None })
        .map_err(|e| e.to_string())
}

fn key(text: &str) -> KeyChord {
    KeyChord::parse(text).unwrap()
}

#[test]
fn every_shipped_preset_parses_and_binds_every_action_somewhere() {
    for (name, _) in PRESETS {
        let map = resolve(name).unwrap_or_else(|e| panic!("preset {name}: {e}"));
        for &action in Action::ALL {
            let (keys, _) = map.bindings_of(action);
            let screens = [
                map.review_bindings_of(action),
                map.train_bindings_of(action),
                map.picker_bindings_of(action),
                map.history_bindings_of(action),
            ];
            assert!(
                !keys.is_empty() || screens.iter().any(|s| !s.is_empty()),
                "preset {name}: no key for {action}"
            );
        }
        let review = map.review_bindings_of(Action::Quit);
        assert!(
            !review.is_empty()
                && !map.bindings_of(Action::Quit).0.is_empty()
                && !map.train_bindings_of(Action::Quit).is_empty(),
            "every screen quits"
        );
    }
    let default = Keymap::default_keymap();
    assert_eq!(default.keys[&key("up")], Action::Throttle);
    assert_eq!(default.keys[&key("ctrl-c")], Action::Quit);
    assert_eq!(default.buttons[&PadButton::South], Action::ToggleAutonomous);
    assert_eq!(default.axes.steering, PadAxis::LeftStickX);
}

#[test]
fn presets_overlay_the_default() {
    let wasd = resolve("wasd").unwrap();
    assert_eq!(wasd.keys[&key("w")], Action::Throttle);
    assert_eq!(wasd.keys[&key("up")], Action::Throttle, "arrows still work");
    let ps = resolve("playstation").unwrap();
    assert_eq!(ps.buttons[&PadButton::Select], Action::ResetCar);
    assert_eq!(ps.buttons[&PadButton::South], Action::ToggleAutonomous);
    assert_eq!(ps.sources, ["preset default", "preset playstation"]);
}

#[test]
fn a_user_file_picks_a_preset_unbinds_and_rebinds() {
    let map = resolve(&fixture("user_overlay.toml")).unwrap();
    assert!(!map.keys.contains_key(&key("w")), "`none` removes the preset's binding");
    assert_eq!(map.keys[&key("a")], Action::SteerLeft, "the rest of wasd stays");
    assert_eq!(map.keys[&key("z")], Action::Bookmark);
    assert_eq!(map.keys[&key("b")], Action::Bookmark, "default bindings stay");
}

#[test]
fn broken_keymaps_fail_naming_file_line_and_key() {
    let cases = [
        ("unknown_key.toml", ":3:", "`hyperdrive`"),
        ("unknown_action.toml", ":4:", "unknown action `fly`"),
        ("duplicate_key.toml", ":3:", "same key as `ctrl-c` (line 2)"),
        ("duplicate_toml_key.toml", ":3:", "duplicate key"),
        ("duplicate_button.toml", ":3:", "`cross` is the same button as `a`"),
        ("unknown_button.toml", ":2:", "unknown button `turbo`"),
        ("bad_deadzone.toml", ":1:", "deadzone 0.95"),
        ("unknown_field.toml", ":3:", "warp_speed"),
        ("unknown_section.toml", ":1:", "unknown section `mouse`"),
    ];
    for (file, line, needle) in cases {
        let err = resolve(&fixture(file)).expect_err(file);
        assert!(err.contains(&format!("{file}{line}")), "{file}: no file:line in `{err}`");
        assert!(err.contains(needle), "{file}: `{needle}` not in `{err}`");
    }
    let missing = resolve("/nonexistent/keys.toml").unwrap_err();
    assert!(missing.starts_with("/nonexistent/keys.toml: "), "{missing}");
}

#[test]
fn the_picker_and_the_history_take_their_keys_from_the_keymap() {
    use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
    use pitwall::tui::App;
    use pitwall::tui::command::Command;
    use pitwall::tui::event::{Event, Input, WorkspaceEvent};
    use pitwall::tui::screen::Screen;
    use pitwall::workspace::SessionSummary;

    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("keys.toml");
    let rebound = "[picker]\nj = \"cursor_down\"\nl = \"open_session\"\nenter = \"none\"\n\n\
                   [history]\nx = \"back\"\nesc = \"none\"\n";
    std::fs::write(&file, rebound).unwrap();
    let keymap = resolve(&file.display().to_string()).unwrap();
    let press = |c| Event::Input(Input::Key(KeyEvent::new(c, KeyModifiers::NONE)));
    let session = |name: &str| SessionSummary {
        path: dir.path().join(name),
        name: name.into(),
        frames: 10,
        revision: 0,
    };
    let mut app = App::new(keymap, 30.0, 25.0);
    app.update(0.0, Event::Workspace(WorkspaceEvent::Sessions(vec![session("b"), session("a")])));
    assert!(app.update(0.1, press(KeyCode::Enter)).is_empty(), "enter is unbound");
    assert!(matches!(&app.screen, Screen::Picker(p) if p.selected == 0));
    app.update(0.2, press(KeyCode::Char('j')));
    assert!(matches!(&app.screen, Screen::Picker(p) if p.selected == 1), "j moves down");
    let out = app.update(0.3, press(KeyCode::Char('l')));
    assert!(
        matches!(out.as_slice(), [Command::OpenSession { path, frame: 0 }] if path.ends_with("a")),
        "l opens the highlighted session: {out:?}"
    );

    app.update(1.0, press(KeyCode::Char('H')));
    assert!(matches!(app.screen, Screen::History(_)));
    app.update(1.1, press(KeyCode::Esc));
    assert!(matches!(app.screen, Screen::History(_)), "esc is unbound in the history");
    app.update(1.2, press(KeyCode::Char('x')));
    assert!(matches!(app.screen, Screen::Drive), "x goes back");
}
