//! The world the cameras see: each feature against a golden image on a fixed seed (tolerant of
//! the last bits, strict on geometry), shadows where the sun puts them, fog that grows with
//! distance, the presets on every built-in track, and `--world` through the binary.
//!
//! Golden images live in `tests/fixtures/world/`, at half size (2x2 box-averaged). A missing or
//! changed one fails and leaves `NAME.new.png` beside it; `PITWALL_UPDATE_GOLDEN=1` rewrites them.

use std::path::PathBuf;
use std::process::Command;
use std::sync::Arc;

use pitwall::sim::camera::{CameraId, HEIGHT, Moment, Pose, Renderer, WIDTH};
use pitwall::sim::track::{Track, TrackPoint};
use pitwall::sim::world::{World, WorldPreset};

/// A long oval with a 3 m wall on the left all the way round and nothing else standing.
const WALLED: &str = r#"
name = "walled"
width_m = 10.0
lanes = 1
runoff_m = 8.0
points = [[0, 0], [150, 0], [300, 0], [360, 60], [300, 120], [150, 120], [0, 120], [-60, 60]]
[start]
position = [100, 0]
heading_deg = 0
[[walls]]
side = "left"
offset_m = 2.0
height_m = 3.0
[scenery]
trees_per_km = 0
billboards_per_km = 0
markers_every_m = 0
"#;

/// The plain world with only `fields` changed.
fn world(fields: &str) -> World {
    World::from_toml(&format!("seed = 11\n{fields}"), "test world").unwrap()
}

fn render_at(track: &Track, s: f64, d: f64, id: CameraId, moment: Moment) -> Vec<u8> {
    let p = track.line.world(TrackPoint { s, d });
    let pose = Pose { x: p[0], y: p[1], heading: track.line.heading_at(s) };
    Renderer::new().render_at(track, pose, moment, id, false).rgb.to_vec()
}

fn render(track: &Track, s: f64, d: f64) -> Vec<u8> {
    render_at(track, s, d, CameraId::Center, Moment::default())
}

fn walled(world: World) -> Arc<Track> {
    Track::from_toml(WALLED, "walled").unwrap().in_world(world)
}

/// Mean luminance of the pixels around `(u, v)` (five across).
fn lum(rgb: &[u8], u: f32, v: f32) -> f64 {
    let (u, v) = (u.round() as usize, v.round() as usize);
    let mut sum = 0.0;
    for x in u - 2..=u + 2 {
        let i = (v * WIDTH + x) * 3;
        sum += f64::from(rgb[i]) + f64::from(rgb[i + 1]) + f64::from(rgb[i + 2]);
    }
    sum / 15.0
}

/// Where ground point `ahead` metres in front of the center camera and `left` to its left
/// lands in the image (the dashboard camera: 1.35 m up, 9.5 degrees down, 138.6 px focal).
fn pixel(ahead: f64, left: f64) -> (f32, f32) {
    let (sp, cp) = 9.5f64.to_radians().sin_cos();
    let depth = ahead * cp + 1.35 * sp;
    let up = ahead * sp - 1.35 * cp;
    ((160.0 - 138.6 * left / depth) as f32, (80.0 - 138.6 * up / depth) as f32)
}

#[test]
fn a_wall_shadow_falls_where_the_sun_puts_it_and_moves_with_it() {
    // Sun from the left (+y on the straight) at 30 degrees: the wall's face is 7 m left of the
    // centerline and 3 m high, so its shadow covers the road from 7 - 3 / tan 30 = 1.80 m left.
    let from_left = walled(world(
        "light = \"sun\"\nsun_elevation_deg = 30\nsun_azimuth_deg = 90\nshadows = 1\n",
    ));
    let rgb = render(&from_left, 40.0, 0.0);
    let ahead = 20.0 - 0.4;
    let edge = 7.0 - 3.0 / 30f64.to_radians().tan();
    let (sun, shade) = (pixel(ahead, edge - 1.0), pixel(ahead, edge + 1.0));
    let (lit, dark) = (lum(&rgb, sun.0, sun.1), lum(&rgb, shade.0, shade.1));
    assert!(dark < 0.65 * lit, "shadow {dark:.1} against sunlit {lit:.1}");
    // The edge itself: two pixels either side of where it should be.
    let at = pixel(ahead, edge);
    let (outside, inside) = (lum(&rgb, at.0 + 3.0, at.1), lum(&rgb, at.0 - 3.0, at.1));
    assert!(inside < 0.8 * outside, "edge at {at:?}: inside {inside:.1}, outside {outside:.1}");

    // The sun from the right: the wall's shadow falls behind it, the road is in the sun.
    let from_right = walled(world(
        "light = \"sun\"\nsun_elevation_deg = 30\nsun_azimuth_deg = 270\nshadows = 1\n",
    ));
    let rgb = render(&from_right, 40.0, 0.0);
    let (a, b) = (lum(&rgb, sun.0, sun.1), lum(&rgb, shade.0, shade.1));
    assert!((a - b).abs() < 0.12 * a, "no shadow on the road: {a:.1} and {b:.1}");
    // A higher sun shortens the shadow: at 60 degrees it reaches 7 - 1.73 = 5.27 m only.
    let high = walled(world(
        "light = \"sun\"\nsun_elevation_deg = 60\nsun_azimuth_deg = 90\nshadows = 1\n",
    ));
    let rgb = render(&high, 40.0, 0.0);
    let (a, b) = (lum(&rgb, shade.0, shade.1), lum(&rgb, sun.0, sun.1));
    assert!((a - b).abs() < 0.12 * b, "2.8 m left is in the sun at 60 degrees: {a:.1}, {b:.1}");
}

#[test]
fn fog_takes_the_road_towards_the_haze_with_distance() {
    let clear = walled(World::default());
    let foggy = walled(world("visibility_m = 150\n"));
    let (a, b) = (render(&clear, 40.0, 0.0), render(&foggy, 40.0, 0.0));
    let haze = (0.66 + 0.72 + 0.76) / 3.0 * 255.0;
    let mut last = f64::INFINITY;
    for ahead in [8.0, 15.0, 30.0, 60.0] {
        let (u, v) = pixel(ahead, 0.0);
        let (plain, fogged) = ((lum(&a, u, v) - haze).abs(), (lum(&b, u, v) - haze).abs());
        let ratio = fogged / plain;
        // The plain world's fog is exp(-z / 350); this one's exp(-3 z / 150).
        let expected = (-3.0 * ahead / 150.0 + ahead / 350.0).exp();
        assert!(
            (ratio - expected).abs() < 0.08 + 0.1 * expected,
            "{ahead} m: {ratio:.3} vs {expected:.3}"
        );
        assert!(fogged < last, "contrast falls with distance: {fogged:.1} at {ahead} m");
        last = fogged;
    }
}

#[test]
fn the_plain_world_is_the_clean_preset_and_every_preset_renders_every_track() {
    for name in Track::builtin_names() {
        let track = Track::builtin(name).unwrap();
        let plain = render(&track, 120.0, 1.0);
        assert_eq!(plain, render(&track.in_world(World::preset(WorldPreset::Clean)), 120.0, 1.0));
        let mut means = Vec::new();
        for preset in [WorldPreset::Realistic, WorldPreset::Hard] {
            let rgb = render(
                &track.in_world(World { seed: Some(3), ..World::preset(preset) }),
                120.0,
                1.0,
            );
            assert_ne!(rgb, plain, "{name}: {preset:?} looks like clean");
            means.push(rgb.iter().map(|&c| f64::from(c)).sum::<f64>() / rgb.len() as f64);
        }
        assert!(means.iter().all(|m| (30.0..220.0).contains(m)), "{name}: exposure {means:?}");
    }
}

#[test]
fn a_world_randomised_per_lap_looks_different_each_lap_and_the_same_on_a_rerun() {
    let track = walled(world("preset = \"realistic\"\nrandomise = \"lap\"\n"));
    let lap =
        |n| render_at(&track, 40.0, 0.0, CameraId::Center, Moment { lap: n, ..Moment::default() });
    assert_ne!(lap(0), lap(1));
    assert_eq!(lap(1), lap(1));
    let session = walled(world("preset = \"realistic\"\nrandomise = \"session\"\n"));
    let at = |n| {
        render_at(&session, 40.0, 0.0, CameraId::Center, Moment { lap: n, ..Moment::default() })
    };
    assert_eq!(at(0), at(4));
}

/// The features one by one, each on the plain world, and the presets, on speedway and lake.
const GOLDEN: &[(&str, &str, &str, f64)] = &[
    (
        "sun-shadows",
        "speedway",
        "light = \"sun\"\nsun_elevation_deg = 20\nsun_azimuth_deg = 250\nshadows = 1\n",
        900.0,
    ),
    (
        "low-sun-glare",
        "speedway",
        "light = \"sun\"\nsun_elevation_deg = 6\nsun_azimuth_deg = 0\n",
        300.0,
    ),
    ("overcast", "lake", "light = \"sun\"\novercast = 0.9\nshadows = 1\n", 1400.0),
    ("fog", "lake", "visibility_m = 120\n", 1400.0),
    ("rain", "speedway", "rain = 0.8\n", 300.0),
    ("surface-wear", "speedway", "surface_wear = 1\n", 520.0),
    ("line-wear", "lake", "line_wear = 0.8\n", 1400.0),
    ("verge", "lake", "verge_variety = 1\n", 1400.0),
    ("kerb-wear", "technical", "surface_wear = 1\n", KERB_TURN_M),
    ("motion", "speedway", "shutter_ms = 20\nsuspension_roll_deg = 3\n", 300.0),
    (
        "camera",
        "lake",
        "exposure_drift_stops = 0.5\nwhite_balance_drift = 0.1\nsensor_noise = 0.03\nvignette = 0.8\n",
        1400.0,
    ),
    ("realistic", "technical", "preset = \"realistic\"\n", 300.0),
    ("hard", "technical", "preset = \"hard\"\n", 300.0),
];

/// Inside a turn of the technical track, with kerbs on both sides in view.
const KERB_TURN_M: f64 = 1200.0;

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/world")
}

/// The image at half size: each pixel the mean of a 2x2 block.
fn half(rgb: &[u8]) -> Vec<u8> {
    let (w, h) = (WIDTH / 2, HEIGHT / 2);
    let mut out = vec![0u8; w * h * 3];
    for y in 0..h {
        for x in 0..w {
            for k in 0..3 {
                let at = |dx: usize, dy: usize| {
                    u32::from(rgb[((2 * y + dy) * WIDTH + 2 * x + dx) * 3 + k])
                };
                out[(y * w + x) * 3 + k] =
                    ((at(0, 0) + at(1, 0) + at(0, 1) + at(1, 1) + 2) / 4) as u8;
            }
        }
    }
    out
}

#[test]
fn each_feature_matches_its_golden_image() {
    let update = std::env::var_os("PITWALL_UPDATE_GOLDEN").is_some();
    let mut failures = Vec::new();
    for (name, track, fields, at) in GOLDEN {
        let track = Track::builtin(track).unwrap().in_world(world(fields));
        let moment = Moment { t_s: 12.5, speed_mps: 20.0, lap: 0, lateral_mps2: 3.0 };
        let image = half(&render_at(&track, *at, 0.5, CameraId::Center, moment));
        let path = golden_dir().join(format!("{name}.png"));
        let (w, h) = ((WIDTH / 2) as u32, (HEIGHT / 2) as u32);
        if update {
            std::fs::create_dir_all(golden_dir()).unwrap();
            image::save_buffer(&path, &image, w, h, image::ExtendedColorType::Rgb8).unwrap();
            continue;
        }
        let differs = match image::open(&path) {
            Ok(golden) => {
                let golden = golden.to_rgb8().into_raw();
                let diffs: Vec<u32> =
                    golden.iter().zip(&image).map(|(a, b)| u32::from(a.abs_diff(*b))).collect();
                let mean = f64::from(diffs.iter().sum::<u32>()) / diffs.len() as f64;
                let far = diffs.iter().filter(|&&d| d > 8).count() as f64 / diffs.len() as f64;
                (golden.len() != image.len() || mean > 1.0 || far > 0.005).then(|| {
                    format!("{name}: mean difference {mean:.2}, {:.2} % over 8", far * 100.0)
                })
            }
            Err(e) => Some(format!("{name}: no golden image ({e})")),
        };
        if let Some(why) = differs {
            let new = golden_dir().join(format!("{name}.new.png"));
            std::fs::create_dir_all(golden_dir()).unwrap();
            let _ = image::save_buffer(&new, &image, w, h, image::ExtendedColorType::Rgb8);
            failures.push(format!("{why}; this run's image is {}", new.display()));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn sim_render_takes_a_world_and_says_which() {
    let out = std::env::temp_dir().join(format!("pitwall-world-render-{}", std::process::id()));
    let run =
        |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_pitwall")).args(args).output().unwrap();
    let done = run(&[
        "sim",
        "render",
        "--track",
        "lake",
        "--world",
        "hard",
        "--world-seed",
        "4",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
    let said = String::from_utf8_lossy(&done.stdout);
    assert!(said.contains("hard"), "{said}");
    let jpeg = std::fs::read(out.join("center.jpg")).unwrap();
    let decoded = image::load_from_memory(&jpeg).unwrap();
    assert_eq!((decoded.width(), decoded.height()), (320, 160));
    let bad = run(&["sim", "render", "--world", "foggy", "--out", out.to_str().unwrap()]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown world \"foggy\""));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_recording_keeps_its_world_and_seed_in_session_toml() {
    let out = std::env::temp_dir().join(format!("pitwall-world-record-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let args = [
        "record",
        "--expert",
        "--track",
        "lake",
        "--laps",
        "1",
        "--speed",
        "60",
        "--cameras",
        "center",
        "--world",
        "realistic",
        "--world-seed",
        "5",
        "--out",
    ];
    let done = Command::new(env!("CARGO_BIN_EXE_pitwall")).args(args).arg(&out).output().unwrap();
    assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
    let info: toml::Table =
        toml::from_str(&std::fs::read_to_string(out.join("session.toml")).unwrap()).unwrap();
    let world = info["world"].as_table().expect("a [world] table");
    assert_eq!(world["preset"].as_str(), Some("realistic"));
    assert_eq!(world["seed"].as_integer(), Some(5));
    // The recorded world renders the recorded frames again.
    let recorded: World = toml::Value::Table(world.clone()).try_into().unwrap();
    assert_eq!(recorded, World { seed: Some(5), ..World::preset(WorldPreset::Realistic) });
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn eval_drives_in_another_world_and_reports_which() {
    let dir = std::env::temp_dir().join(format!("pitwall-world-eval-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("seeded.safetensors");
    let m = model.to_str().unwrap();
    let run =
        |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_pitwall")).args(args).output().unwrap();
    assert!(run(&["model", "init", "--seed", "1", "--out", m]).status.success());
    let eval = ["eval", "--model", m, "--set-speed", "30", "--laps", "1", "--no-history"];
    let report = |extra: &[&str]| -> serde_json::Value {
        let done = run(&[&eval[..], extra, &["--json"]].concat());
        // An untrained network fails the protocol, and says so after its report.
        assert!(!done.status.success());
        serde_json::from_slice(&done.stdout).expect("a JSON report")
    };
    let plain = report(&[]);
    assert!(plain.get("world").is_none(), "the plain world is not recorded: {plain}");
    let hard = report(&["--world", "hard", "--world-seed", "9"]);
    assert_eq!(hard["world"]["preset"], "hard", "{hard}");
    assert_eq!(hard["world"]["seed"], 9);
    let text = run(&[&eval[..], &["--world", "realistic"]].concat());
    let said = String::from_utf8_lossy(&text.stdout);
    assert!(said.starts_with("world: realistic"), "{said}");
    let _ = std::fs::remove_dir_all(&dir);
}
