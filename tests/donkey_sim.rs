//! `pitwall sim serve-donkey` against a client of the Donkey simulator's protocol written from
//! gym-donkeycar's sources (`tests/python/donkey_gym_client.py`, standard library only): scene
//! selection, a car loaded, telemetry with a donkeycar camera's JPEG at the simulator's rate, a
//! reset, controls answered until a lap is done.

mod common;

use std::io::{BufRead as _, BufReader};
use std::net::TcpListener;
use std::process::{Command, Stdio};

use serde_json::Value;

#[test]
fn a_gym_donkeycar_style_client_drives_a_lap_of_serve_donkey() {
    let port = TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let mut server = Command::new(env!("CARGO_BIN_EXE_pitwall"))
        .args(["sim", "serve-donkey", "--lockstep", "--listen", &format!("127.0.0.1:{port}")])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut log = BufReader::new(server.stderr.take().unwrap()).lines();
    let first = log.next().unwrap().unwrap();
    assert!(first.contains("listening on"), "{first}");
    let out = Command::new("python3")
        .arg(common::python::script("donkey_gym_client.py"))
        .args(["127.0.0.1", &port.to_string(), "lake", "1"])
        .output()
        .unwrap();
    let _ = server.kill();
    let _ = server.wait();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let seen: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(seen["scene_names"], serde_json::json!(["speedway", "technical", "lake"]));
    assert_eq!(seen["sizes"], serde_json::json!([[160, 120]]), "a donkeycar camera's frames");
    assert_eq!(seen["resets"], 1);
    let laps = seen["laps"].as_array().unwrap();
    assert_eq!(laps.len(), 1, "{seen}");
    let lap_s = laps[0].as_f64().unwrap();
    // One telemetry per 50 ms of simulated time, the 5 s before the reset included.
    let telemetry = seen["telemetry"].as_f64().unwrap();
    assert!((telemetry - (lap_s + 5.0) * 20.0).abs() < 40.0, "{telemetry} for a {lap_s} s lap");
    assert!((seen["median_step_s"].as_f64().unwrap() - 0.05).abs() < 1e-6);
    let rest: Vec<String> = log.map_while(Result::ok).collect();
    assert!(rest.iter().any(|l| l.contains("lake loaded")), "{rest:?}");
    assert!(!rest.iter().any(|l| l.contains("unknown message")), "{rest:?}");
}

/// pitwall's client side (`drive --sim donkey`'s link) against a Python server replaying the
/// simulator's side: scene selection, the car loaded, telemetry with and without comma
/// decimals, and a reset asked for from pitwall.
#[test]
fn the_donkey_link_plays_the_client_side_against_a_replayed_simulator() {
    use pitwall::link::donkey::client::{DonkeyLink, DonkeyLinkConfig};
    use pitwall::link::{LinkCommand, LinkEvent, SimLink as _};
    use pitwall::sim::Controls;

    let dir = tempfile::tempdir().unwrap();
    let shots = dir.path().join("shots");
    let rendered = Command::new(env!("CARGO_BIN_EXE_pitwall"))
        .args(["sim", "render", "--track", "lake", "--at", "300", "--out"])
        .arg(&shots)
        .output()
        .unwrap();
    assert!(rendered.status.success());
    let port = TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let frames = 6;
    let mut sim = Command::new("python3")
        .arg(common::python::script("donkey_sim_server.py"))
        .args([&port.to_string(), "mountain_track"])
        .arg(shots.join("center.jpg"))
        .arg(frames.to_string())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = BufReader::new(sim.stdout.take().unwrap()).lines();
    assert_eq!(out.next().unwrap().unwrap(), "listening");

    let (tx, rx) = std::sync::mpsc::channel();
    let config = DonkeyLinkConfig {
        connect: format!("127.0.0.1:{port}"),
        scene: Some("mountain_track".into()),
        speed_cap_mph: 30.0,
        set_speed_mph: 25.0,
        origin: std::time::Instant::now(),
    };
    let mut link = DonkeyLink::spawn(config, Box::new(move |e| drop(tx.send(e)))).unwrap();
    let expert = Controls { steering: 0.3, throttle: 0.6, brake: 0.0 };
    link.send(LinkCommand::Expert { controls: expert, input_t: None });
    let mut seen = Vec::new();
    let mut errors = Vec::new();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while seen.len() < frames && std::time::Instant::now() < deadline {
        match rx.recv_timeout(std::time::Duration::from_secs(1)) {
            Ok(LinkEvent::Frame(frame)) => seen.push(frame),
            Ok(LinkEvent::Error(e)) => errors.push(e),
            _ => {}
        }
    }
    assert_eq!(seen.len(), frames, "frames; errors: {errors:?}");
    for frame in &seen {
        // 1.5 m/s and -0.25 of full lock, whether written with a comma or a point.
        assert!((frame.frame.speed_mph - 1.5 / 0.447_04).abs() < 1e-3, "{}", frame.frame.speed_mph);
        assert!((frame.frame.steering_deg + 6.25).abs() < 1e-9, "{}", frame.frame.steering_deg);
        let center = frame.frame.cameras.center.as_ref().expect("the center image decodes");
        assert_eq!((center.width, center.height), (320, 160));
        assert_eq!(frame.executed, expert);
    }
    link.send(LinkCommand::ResetCar);
    let line = out.next().expect("the replayed simulator reports").unwrap();
    drop(link);
    let status = sim.wait().unwrap();
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut sim.stderr.take().unwrap(), &mut stderr).unwrap();
    assert!(status.success(), "{stderr}");
    let got: Value = serde_json::from_str(&line).unwrap();
    assert_eq!(got["scene"], "mountain_track");
    assert_eq!(got["reset"], true);
    let controls = got["controls"].as_array().unwrap();
    assert_eq!(controls.len(), frames + 1);
    for control in controls {
        assert_eq!(control["steering"], "0.3000", "{control}");
        assert_eq!(control["throttle"], "0.6000", "{control}");
        assert_eq!(control["brake"], "0.0000", "{control}");
    }
    assert!(errors.is_empty(), "{errors:?}");
}
