//! The Donkey Car parts: opening a 50,000-record donkeycar tub in the review screen (index,
//! effective view, marks), and the Donkey link's round trip on loopback (a simulator sending
//! telemetry with a real 160 x 120 JPEG to pitwall's client, which answers with a `control`
//! through the expert's path, as the drive screen's link does).
//!
//! The tub is written as donkeycar writes one (catalogs of 1,000 records with their line
//! lengths), its images hard links to one real rendered frame, so opening reads what opening a
//! real tub reads.

use std::io::{Read as _, Write as _};
use std::net::TcpListener;
use std::time::{Duration, Instant};

use super::recording::Scratch;
use super::{BenchReport, Effort, lap_poses};
use crate::link::donkey::client::{DonkeyLink, DonkeyLinkConfig};
use crate::link::donkey::wire;
use crate::recording::tub_write::python_json;
use crate::sim::camera::{CameraId, CameraSpec, HEIGHT, Renderer, WIDTH, encode_jpeg};
use crate::sim::track::Track;

/// The review screen's open time on a 50,000-record donkeycar tub of real rendered frames.
pub(super) fn review_tub(track: &Track, effort: Effort, report: &mut BenchReport) {
    let mut renderer = Renderer::new();
    let mut rgb = vec![0u8; WIDTH * HEIGHT * 3];
    let spec = CameraSpec::dashboard(CameraId::Center);
    renderer.render_into(track, lap_poses(track)[0], &spec, &mut rgb);
    let frame =
        crate::sim::camera::donkey::donkey_jpeg(&encode_jpeg(&rgb, WIDTH as u32, HEIGHT as u32));
    let records = effort.count(super::recording::OPEN_FRAMES as usize);
    match frame.ok().and_then(|jpeg| tub_open_ms(&jpeg, records)) {
        Some(ms) => report.review_open_tub_50k_ms = super::measured("review_open_tub_50k_ms", ms),
        None => {
            eprintln!("pitwall bench: the tub could not be made; review_open_tub_50k_ms left out");
        }
    }
}

/// The Donkey link's round trip, with a real rendered frame as a donkeycar camera's.
pub(super) fn link_parts(jpeg: &[u8], effort: Effort, report: &mut BenchReport) {
    let donkey_frame = crate::sim::camera::donkey::donkey_jpeg(jpeg).unwrap_or_default();
    match link_roundtrip(&donkey_frame, effort.count(500)) {
        Some((p50, p99)) => {
            report.link_donkey_roundtrip_ms_p50 = Some(p50);
            report.link_donkey_roundtrip_ms_p99 = Some(p99);
        }
        None => {
            eprintln!("pitwall bench: the Donkey link failed; link_donkey_roundtrip_* left out");
        }
    }
}

/// Median of three opens of a `records`-record tub in the review screen, ms.
pub fn tub_open_ms(jpeg: &[u8], records: usize) -> Option<f64> {
    let scratch = Scratch::new("tub");
    let images = scratch.0.join("images");
    std::fs::create_dir_all(&images).ok()?;
    let real = scratch.0.join("frame.jpg");
    std::fs::write(&real, jpeg).ok()?;
    let mut catalogs = Vec::new();
    for start in (0..records).step_by(1000) {
        let (mut text, mut lengths) = (String::new(), Vec::new());
        for i in start..(start + 1000).min(records) {
            let name = format!("{i}_cam_image_array_.jpg");
            std::fs::hard_link(&real, images.join(&name)).ok()?;
            let record = serde_json::json!({
                "_index": i,
                "_session_id": "26-12-22_0",
                "_timestamp_ms": 1_797_926_804_412_i64 + 50 * i as i64,
                "cam/image_array": name,
                "user/angle": ((i as f64) / 40.0).sin() * 0.5,
                "user/mode": "user",
                "user/throttle": 0.3,
            });
            let line = python_json(&record) + "\n";
            lengths.push(line.len());
            text.push_str(&line);
        }
        let n = catalogs.len();
        std::fs::write(scratch.0.join(format!("catalog_{n}.catalog")), text).ok()?;
        let manifest = serde_json::json!({
            "created_at": 1_797_926_804.4, "line_lengths": lengths,
            "path": format!("catalog_{n}.catalog_manifest"), "start_index": start,
        });
        std::fs::write(
            scratch.0.join(format!("catalog_{n}.catalog_manifest")),
            python_json(&manifest) + "\n",
        )
        .ok()?;
        catalogs.push(format!("catalog_{n}.catalog"));
    }
    let manifest = [
        serde_json::json!(["cam/image_array", "user/angle", "user/throttle", "user/mode"]),
        serde_json::json!(["image_array", "float", "float", "str"]),
        serde_json::json!({}),
        serde_json::json!({ "created_at": 1_797_926_804.4 }),
        serde_json::json!({
            "paths": catalogs, "current_index": records, "max_len": 1000, "deleted_indexes": [],
        }),
    ];
    let text: String = manifest.iter().map(|l| python_json(l) + "\n").collect();
    std::fs::write(scratch.0.join("manifest.json"), text).ok()?;
    Some(super::review::review_open_ms(&scratch.0, records))
}

/// Median and 99th percentile (ms) of `round_trips` telemetry-to-control round trips.
pub fn link_roundtrip(jpeg: &[u8], round_trips: usize) -> Option<(f64, f64)> {
    use base64::Engine as _;
    let listener = TcpListener::bind("127.0.0.1:0").ok()?;
    let config = DonkeyLinkConfig {
        connect: listener.local_addr().ok()?.to_string(),
        scene: None,
        speed_cap_mph: 30.0,
        set_speed_mph: 25.0,
        origin: Instant::now(),
    };
    let link = DonkeyLink::spawn(config, Box::new(drop)).ok()?;
    let (mut sim, _) = listener.accept().ok()?;
    sim.set_nodelay(true).ok()?;
    sim.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
    let mut buffer = Vec::new();
    let mut await_message = |sim: &mut std::net::TcpStream, kind: &str| -> Option<()> {
        let mut chunk = [0u8; 4096];
        loop {
            for message in wire::take_messages(&mut buffer).ok()? {
                if message.get("msg_type").and_then(serde_json::Value::as_str) == Some(kind) {
                    return Some(());
                }
            }
            let n = sim.read(&mut chunk).ok().filter(|&n| n > 0)?;
            buffer.extend_from_slice(&chunk[..n]);
        }
    };
    sim.write_all(wire::scene_selection_ready().as_bytes()).ok()?;
    await_message(&mut sim, "get_scene_names")?;
    sim.write_all(wire::scene_names(&["generated_road"]).as_bytes()).ok()?;
    await_message(&mut sim, "load_scene")?;
    sim.write_all(wire::car_loaded().as_bytes()).ok()?;
    let image = base64::engine::general_purpose::STANDARD.encode(jpeg);
    let telemetry = wire::line(&serde_json::json!({
        "msg_type": "telemetry", "steering_angle": 0.0, "throttle": 0.3, "speed": 2.5,
        "image": image, "hit": "none", "pos_x": 1.5, "pos_y": 0.6, "pos_z": 3.2, "time": 1.0,
        "cte": 0.1, "activeNode": 3, "totalNodes": 250,
    }));
    let mut times = Vec::with_capacity(round_trips);
    for _ in 0..round_trips + 20 {
        let t = Instant::now();
        sim.write_all(telemetry.as_bytes()).ok()?;
        await_message(&mut sim, "control")?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    drop(link);
    let mut times = times.split_off(20);
    Some((super::median(&mut times), super::percentile(&mut times, 0.99)))
}
