//! Interop with the real Python stack that Udacity-era users run: python-socketio 4.6.1 with
//! python-engineio 3.13.2 from PyPI, in a virtualenv this test creates (and keeps under the
//! target directory). A Unity-like Python client drives `pitwall serve`, and a drive.py-style
//! Python server drives `pitwall sim connect`. When the package registry cannot be reached it
//! fails under `CI=true` and elsewhere says it skipped, past the harness's capture.

mod common;

use std::io::{BufRead as _, BufReader};
use std::net::{TcpListener, TcpStream};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const PACKAGES: [&str; 4] = [
    "python-socketio==4.6.1",
    "python-engineio==3.13.2",
    "websocket-client==1.9.2",
    "eventlet==0.41.4",
];

/// The virtualenv's python, creating it once per test run; `None` (with the reason shown)
/// when the registry is unreachable.
fn python() -> Option<PathBuf> {
    static PYTHON: std::sync::OnceLock<Option<PathBuf>> = std::sync::OnceLock::new();
    PYTHON.get_or_init(|| common::python::venv("pyvenv-socketio4", &PACKAGES)).clone()
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

use common::python::script;

fn pitwall() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pitwall"))
}

#[test]
fn a_python_socketio_4_client_gets_a_steer_for_every_telemetry_from_pitwall_serve() {
    let Some(python) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.safetensors");
    assert!(pitwall().args(["model", "init", "--out"]).arg(&model).status().unwrap().success());
    let shots = dir.path().join("shots");
    assert!(
        pitwall()
            .args(["sim", "render", "--track", "lake", "--at", "300", "--out"])
            .arg(&shots)
            .output()
            .unwrap()
            .status
            .success()
    );
    let port = free_port();
    let mut serve = pitwall()
        .args(["serve", "--listen", &format!("127.0.0.1:{port}"), "--model"])
        .arg(&model)
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    // Wait for the server to say it listens.
    let mut lines = BufReader::new(serve.stderr.take().unwrap()).lines();
    assert!(lines.next().unwrap().unwrap().contains("listening on"));
    let out = Command::new(&python)
        .args(["-W", "ignore"])
        .arg(script("unity_like_client.py"))
        .arg(format!("http://127.0.0.1:{port}"))
        .arg(shots.join("center.jpg"))
        .arg("40")
        .output()
        .unwrap();
    let _ = serve.kill();
    let _ = serve.wait();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let result: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap_or(""))
        .unwrap_or_else(|e| panic!("{e}: {stdout} {}", String::from_utf8_lossy(&out.stderr)));
    assert_eq!(result["steers"], 40, "{result}");
    assert_eq!(result["bad"], 0, "every steer carries string values: {result}");
    assert_eq!(result["manual"], 1, "null telemetry was answered with manual: {result}");
}

#[test]
fn a_drive_py_style_server_drives_pitwall_sim_connect() {
    let Some(python) = python() else { return };
    let port = free_port();
    let server = Command::new(&python)
        .args(["-W", "ignore"])
        .arg(script("drive_py_server.py"))
        .args([port.to_string(), "50".into()])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the eventlet server accepts connections.
    let deadline = Instant::now() + Duration::from_secs(30);
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(Instant::now() < deadline, "the Python server did not start");
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = pitwall()
        .args([
            "sim",
            "connect",
            "--url",
            &format!("ws://127.0.0.1:{port}"),
            "--frames",
            "200",
            "--no-reconnect",
            "--json",
        ])
        .output()
        .unwrap();
    let served = server.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let client: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let python_side: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&served.stdout).lines().last().unwrap())
            .unwrap();
    assert_eq!(python_side["telemetry"], 50, "{python_side}");
    assert_eq!(python_side["images"], 50, "every telemetry carried a base64 JPEG: {python_side}");
    assert!(client["steers"].as_u64().unwrap() >= 50, "{client}");
    assert!(
        python_side["max_speed"].as_f64().unwrap() > 3.0,
        "the PI throttle moved the car: {python_side}"
    );
}
