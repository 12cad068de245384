//! Worlds: presets, overrides, validation and the seeded draws.

use super::*;

#[test]
fn the_default_world_is_the_plain_clean_preset_and_the_others_are_not() {
    assert!(World::default().is_plain());
    assert_eq!(World::default().preset, WorldPreset::Clean);
    assert!(!World::preset(WorldPreset::Realistic).is_plain());
    assert!(!World::preset(WorldPreset::Hard).is_plain());
    for preset in WorldPreset::ALL {
        let spec = WorldSpec { preset: Some(preset), ..WorldSpec::default() };
        assert_eq!(spec.resolve("test").unwrap(), World::preset(preset), "{preset:?}");
    }
}

#[test]
fn fields_override_the_preset_and_bad_values_name_the_field() {
    let w = World::from_toml("preset = \"realistic\"\nrain = 0.5\nseed = 3\n", "w.toml").unwrap();
    assert_eq!(w.rain, 0.5);
    assert_eq!(w.seed, Some(3));
    assert_eq!(w.shadows, World::preset(WorldPreset::Realistic).shadows);
    let under = World::from_toml("[world]\npreset = \"hard\"\nvignette = 0\n", "t.toml").unwrap();
    assert_eq!((under.preset, under.vignette), (WorldPreset::Hard, 0.0));
    let err = World::from_toml("rain = 1.5\n", "w.toml").unwrap_err().to_string();
    assert!(err.contains("w.toml") && err.contains("`rain`") && err.contains("1.5"), "{err}");
    let err = World::from_toml("sun_elevation_deg = nan\n", "w.toml").unwrap_err().to_string();
    assert!(err.contains("sun_elevation_deg"), "{err}");
    let err = World::from_toml("jpeg_quality = 10\n", "w.toml").unwrap_err().to_string();
    assert!(err.contains("jpeg_quality"), "{err}");
    let err = World::from_toml("fog = 1\n", "w.toml").unwrap_err().to_string();
    assert!(err.contains("fog"), "unknown fields are refused: {err}");
    assert!(matches!(World::choose("no-such-world"), Err(WorldError::Unknown(_))));
    assert_eq!(World::choose("hard").unwrap(), World::preset(WorldPreset::Hard));
}

#[test]
fn a_world_survives_the_session_file_round_trip() {
    let mut world = World::preset(WorldPreset::Hard);
    world.randomise = Randomise::Lap;
    world.seed = Some(99);
    let text = toml::to_string(&world).unwrap();
    let back: World = toml::from_str(&text).unwrap();
    assert_eq!(back, world);
}

#[test]
fn looks_are_drawn_from_the_seed_per_session_or_per_lap() {
    let fixed = World { seed: Some(5), ..World::preset(WorldPreset::Realistic) };
    assert_eq!(fixed.look(0).world.sun_elevation_deg, fixed.sun_elevation_deg);
    assert_eq!(fixed.look(0), fixed.look(7), "not randomised: every lap alike");

    let session = World { randomise: Randomise::Session, ..fixed.clone() };
    assert_eq!(session.look(0), session.look(3), "one draw for the whole session");
    assert_ne!(session.look(0).world.sun_azimuth_deg, fixed.sun_azimuth_deg);
    let other_seed = World { seed: Some(6), ..session.clone() };
    assert_ne!(session.look(0), other_seed.look(0));

    let per_lap = World { randomise: Randomise::Lap, ..fixed.clone() };
    let laps: Vec<WorldLook> = (0..4).map(|lap| per_lap.look(lap)).collect();
    assert_ne!(laps[0], laps[1]);
    assert_ne!(laps[1].key, laps[2].key);
    assert_eq!(per_lap.look(2), laps[2], "the same lap draws the same look");
    for look in &laps {
        let w = &look.world;
        assert_eq!(w.rain, 0.0, "a dry world stays dry");
        assert!((8.0..=75.0).contains(&w.sun_elevation_deg));
        assert!((fixed.shadows * 0.5..=1.0).contains(&w.shadows));
        assert!((20..=95).contains(&w.jpeg_quality));
        assert_eq!(w.randomise, Randomise::Off);
    }
}

#[test]
fn a_session_seeds_a_randomised_world_once_and_leaves_a_fixed_one_alone() {
    let random = World { randomise: Randomise::Session, ..World::default() };
    assert_eq!(random.clone().seeded(|| 9).seed, Some(9));
    let given = World { seed: Some(4), ..random };
    assert_eq!(given.clone().seeded(|| 9).seed, Some(4));
    assert_eq!(World::default().seeded(|| 9).seed, None);
}
