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
