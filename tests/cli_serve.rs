//! `pitwall serve` as a user runs it: the real binary answering the built-in sim's client and
//! recording what it sends, and answering a Unity-style client with numbers up to its limit.

use std::process::Command;

fn pitwall(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_pitwall")).args(args).output().expect("the binary runs")
}

#[test]
fn serve_records_what_sim_connect_sends() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.safetensors");
    let session = dir.path().join("udacity-run");
    assert!(pitwall(&["model", "init", "--out", model.to_str().unwrap()]).status.success());
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let listen = format!("127.0.0.1:{port}");
    let mut serve = Command::new(env!("CARGO_BIN_EXE_pitwall"))
        .args(["serve", "--listen", &listen, "--max-telemetry", "30", "--set-speed", "15"])
        .arg("--model")
        .arg(&model)
        .arg("--record")
        .arg(&session)
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = std::io::BufRead::lines(std::io::BufReader::new(serve.stderr.take().unwrap()));
    assert!(stderr.next().unwrap().unwrap().contains("listening on"));
    let client = pitwall(&[
        "sim",
        "connect",
        "--url",
        &format!("ws://{listen}"),
        "--frames",
        "40",
        "--no-reconnect",
        "--json",
    ]);
    let served = serve.wait_with_output().unwrap();
    assert!(served.status.success());
    assert!(
        String::from_utf8_lossy(&served.stdout).contains("recorded 30 frames"),
        "{}",
        String::from_utf8_lossy(&served.stdout)
    );
    let report: serde_json::Value = serde_json::from_slice(&client.stdout).unwrap();
    assert!(report["steers"].as_u64().unwrap() >= 30, "{report}");
    let s = pitwall::recording::Session::open(&session).unwrap();
    assert_eq!(s.len(), 30);
    let info = s.info.as_ref().unwrap();
    assert_eq!(
        (info.simulator.as_str(), info.cameras.as_slice()),
        ("udacity", &["center".to_owned()][..])
    );
    assert_eq!(info.set_speed_mph, Some(15.0));
    for f in &s.frames {
        assert!(f.complete() && f.images[1].is_none());
        let r = f.record.as_ref().unwrap();
        assert_eq!(r.control, pitwall::recording::ControlMode::Autonomous);
        assert!(
            r.model_steering.is_some() && r.lateral_offset_m.is_none(),
            "no truth over the Udacity link"
        );
    }
}

#[test]
fn serve_answers_the_unity_sim_with_numbers_under_numeric_json_and_stops_at_its_limit() {
    use std::io::{BufRead, BufReader};
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("seeded.safetensors");
    let m = model.to_str().unwrap();
    assert!(pitwall(&["model", "init", "--seed", "2", "--out", m]).status.success());
    let mut serve = Command::new(env!("CARGO_BIN_EXE_pitwall"))
        .args(["serve", "--model", m, "--listen", "127.0.0.1:0", "--numeric-json"])
        .args(["--max-telemetry", "2"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(serve.stderr.take().unwrap()).lines();
    let addr = lines
        .by_ref()
        .map_while(Result::ok)
        .find_map(|l| Some(l.strip_prefix("pitwall: listening on ")?.split(';').next()?.to_owned()))
        .expect("serve says where it listens");
    let (mut ws, _) =
        tungstenite::connect(format!("ws://{addr}/socket.io/?EIO=4&transport=websocket")).unwrap();
    let pixels: Vec<u8> = (0..320 * 160 * 3u32).map(|i| (i * 5 % 253) as u8).collect();
    let jpeg = pitwall::sim::camera::encode_jpeg(&pixels, 320, 160);
    let telemetry = pitwall::link::udacity::wire::telemetry(&pitwall::link::udacity::Telemetry {
        steering_deg: 0.0,
        throttle: 0.2,
        speed_mph: 12.0,
        jpeg,
    });
    for _ in 0..2 {
        ws.send(tungstenite::Message::text(telemetry.clone())).unwrap();
        let steer = loop {
            if let tungstenite::Message::Text(t) = ws.read().unwrap()
                && t.starts_with("42[\"steer\"")
            {
                break t.as_str().to_owned();
            }
        };
        // Numbers, not the strings the Term 1 sims take.
        let value: serde_json::Value = serde_json::from_str(&steer[2..]).unwrap();
        assert!(value[1]["steering_angle"].is_number(), "{steer}");
        assert!(value[1]["throttle"].is_number(), "{steer}");
    }
    let out = serve.wait_with_output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("answered 2 telemetry messages"));
}

#[test]
fn sim_connect_realtime_paces_its_frames_to_the_wall_clock() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.safetensors");
    assert!(pitwall(&["model", "init", "--out", model.to_str().unwrap()]).status.success());
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let listen = format!("127.0.0.1:{port}");
    let mut serve = Command::new(env!("CARGO_BIN_EXE_pitwall"))
        .args(["serve", "--listen", &listen, "--max-telemetry", "40", "--model"])
        .arg(&model)
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut stderr = std::io::BufRead::lines(std::io::BufReader::new(serve.stderr.take().unwrap()));
    assert!(stderr.next().unwrap().unwrap().contains("listening on"));
    let url = format!("ws://{listen}");
    let started = std::time::Instant::now();
    let client = pitwall(&[
        "sim",
        "connect",
        "--url",
        &url,
        "--frames",
        "20",
        "--realtime",
        "--no-reconnect",
        "--json",
    ]);
    let wall_s = started.elapsed().as_secs_f64();
    serve.kill().unwrap();
    let _ = serve.wait();
    assert!(client.status.success(), "{}", String::from_utf8_lossy(&client.stderr));
    let report: serde_json::Value = serde_json::from_slice(&client.stdout).unwrap();
    let sim_s = report["sim_s"].as_f64().unwrap();
    // 20 telemetry messages: two at 0 s (on the WebSocket open and on the Engine.IO open), then
    // one per steer, each after a 0.1 s frame simulated.
    assert!((sim_s - 1.8).abs() < 1e-6, "{report}");
    assert!(
        wall_s >= sim_s - 0.05,
        "{sim_s} simulated seconds took only {wall_s:.2} s of wall time"
    );
}
