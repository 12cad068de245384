//! The command line as a user runs it: the real binary, its output and exit status.

use std::process::Command;

fn pitwall(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_pitwall")).args(args).output().expect("the binary runs")
}

#[test]
fn tracks_lists_the_built_in_tracks_with_lengths_and_turns() {
    let out = pitwall(&["tracks", "--json"]);
    assert!(out.status.success());
    let rows: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<&str> =
        rows.as_array().unwrap().iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["speedway", "technical", "lake"]);
    assert_eq!(rows[0]["turns"], 4);
    let table = String::from_utf8(pitwall(&["tracks"]).stdout).unwrap();
    assert!(table.contains("speedway") && table.contains("1.60"), "{table}");
}

#[test]
fn sim_run_json_reports_laps_speed_wall_time_and_frames() {
    let out = pitwall(&[
        "sim",
        "run",
        "--expert",
        "--track",
        "lake",
        "--laps",
        "1",
        "--speed",
        "30",
        "--cameras",
        "none",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let laps = v["laps"].as_array().unwrap();
    assert_eq!(laps.len(), 1);
    for key in ["time_s", "edge_excursions", "collisions"] {
        assert!(laps[0].get(key).is_some(), "lap key {key}");
    }
    assert!(laps[0]["time_s"].as_f64().unwrap() > 100.0);
    assert!((v["max_speed_mph"].as_f64().unwrap() - 30.0).abs() < 1.0);
    assert!(v["wall_s"].as_f64().unwrap() > 0.0);
    assert!(v["frames"].as_u64().unwrap() > 1000);
}

#[test]
fn sim_render_writes_the_three_cameras() {
    let dir = tempfile::tempdir().unwrap();
    let out = pitwall(&[
        "sim",
        "render",
        "--track",
        "speedway",
        "--at",
        "700",
        "--out",
        dir.path().to_str().unwrap(),
        "--png",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for cam in ["center", "left", "right"] {
        for ext in ["jpg", "png"] {
            let img = image::open(dir.path().join(format!("{cam}.{ext}"))).unwrap();
            assert_eq!((img.width(), img.height()), (320, 160));
        }
    }
}

#[test]
fn bad_arguments_fail_with_one_line_naming_the_problem() {
    let out = pitwall(&["sim", "run", "--expert", "--track", "nowhere", "--speed", "30"]);
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("nowhere"), "{err}");
    let out = pitwall(&["sim", "run", "--expert", "--speed", "30", "--race"]);
    assert!(!out.status.success(), "--speed and --race exclude each other");
}

#[test]
fn record_info_and_export_work_on_a_real_session() {
    let dir = tempfile::tempdir().unwrap();
    let session = dir.path().join("run1");
    let s = session.to_str().unwrap();
    let out = pitwall(&[
        "record",
        "--expert",
        "--track",
        "lake",
        "--laps",
        "1",
        "--race",
        "--cameras",
        "center",
        "--out",
        s,
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let frames = v["recording"]["frames"].as_u64().unwrap();
    assert_eq!(frames, v["run"]["frames"].as_u64().unwrap(), "every frame was recorded");

    let out = pitwall(&["info", s, "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(info["frames"].as_u64(), Some(frames));
    assert_eq!(info["track"], "lake");
    assert_eq!(info["laps_driven"], 1);
    assert_eq!(info["cameras"]["left"], 0);
    assert_eq!(info["missing_images"], 0);
    assert!((info["rate_hz"].as_f64().unwrap() - 10.0).abs() < 1e-6);
    let histogram = info["steering"]["histogram"].as_array().unwrap();
    assert_eq!(histogram.iter().map(|c| c.as_u64().unwrap()).sum::<u64>(), frames);
    assert_eq!(info["control"]["manual"].as_u64(), Some(frames));

    let exported = dir.path().join("plain");
    let out = pitwall(&["export", s, "--out", exported.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let log = std::fs::read_to_string(exported.join("driving_log.csv")).unwrap();
    assert_eq!(log.lines().count() as u64, frames);
    let out = pitwall(&["export", s, "--out", exported.to_str().unwrap()]);
    assert!(!out.status.success(), "export never overwrites");
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("already holds a recording"), "{err}");

    let out = pitwall(&["record", "--expert", "--race", "--out", s]);
    assert!(!out.status.success(), "record never appends without --resume");
}

#[test]
fn model_init_info_and_a_steering_only_model_needs_a_set_speed() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("m.safetensors");
    let f = file.to_str().unwrap();
    let out = pitwall(&["model", "init", "--out", f, "--seed", "3"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = pitwall(&["model", "info", f, "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(meta["format"], "pitwall-pilotnet");
    assert_eq!(meta["preprocess"]["crop_top"], 60);
    assert_eq!(meta["heads"]["throttle"]["trained"], false);
    let out = pitwall(&["sim", "run", "--model", f, "--race", "--track", "lake"]);
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("steers only: give --speed"), "{err}");
    let out = pitwall(&["model", "info", dir.path().join("none").to_str().unwrap()]);
    assert!(!out.status.success());
}

#[test]
fn bad_drive_and_review_arguments_refuse_to_start_and_say_why() {
    let fail = |args: &[&str]| {
        let out = pitwall(args);
        assert!(!out.status.success(), "{args:?} started");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    // Bare `pitwall` takes the drive screen's options.
    let err =
        fail(&["--workspace", "ws-that-is-never-made", "--model", "no-such-model.safetensors"]);
    assert!(err.contains("--model") && err.contains("no-such-model.safetensors"), "{err}");
    let err = fail(&["--keymap", "foo"]);
    assert!(
        err.contains("foo") && err.contains("not a preset (default, wasd, xbox, playstation)"),
        "{err}"
    );
    let err = fail(&["--track", "no-such-track"]);
    assert!(err.contains("no-such-track"), "{err}");
    let err = fail(&["review", "/no/such/session"]);
    assert!(err.contains("/no/such/session: no such folder"), "{err}");
    assert!(!std::path::Path::new("ws-that-is-never-made").exists());
}

#[test]
fn threads_is_a_global_option_that_training_honours_records_and_does_not_change_the_result() {
    let dir = tempfile::tempdir().unwrap();
    let session = dir.path().join("lap");
    let s = session.to_str().unwrap();
    let out = pitwall(&[
        "record",
        "--expert",
        "--track",
        "speedway",
        "--laps",
        "1",
        "--speed",
        "80",
        "--cameras",
        "center",
        "--no-history",
        "--out",
        s,
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // Anywhere after the subcommand, as any global option.
    let mut models = Vec::new();
    for (args, threads) in [
        (vec!["train", "--threads", "1", s], "1"),
        (vec!["train", s, "--threads", "2"], "2"),
        (vec!["train", s, "--threads", "4"], "4"),
    ] {
        let model = dir.path().join(format!("m{threads}.safetensors"));
        let m = model.to_str().unwrap();
        let mut args = args;
        args.extend(["--out", m, "--epochs", "1", "--frames", "300", "--no-history"]);
        let out = pitwall(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let info = pitwall(&["model", "info", "--json", m]);
        let meta: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
        assert_eq!(meta["training"]["settings"]["threads"], threads, "{meta}");
        models.push(pitwall::model::Model::load(&model).unwrap());
    }
    // The same seeded run on one, two and four threads: the same weights, bit for bit.
    let weights = |m: &pitwall::model::Model| {
        let mut all: Vec<(String, Vec<f32>)> = m
            .tensors()
            .iter()
            .map(|(k, t)| (k.clone(), t.flatten_all().unwrap().to_vec1::<f32>().unwrap()))
            .collect();
        all.sort_by(|a, b| a.0.cmp(&b.0));
        all
    };
    for other in &models[1..] {
        assert!(weights(&models[0]) == weights(other), "training depends on the thread count");
    }
    // What shaped the data is recorded beside the threads.
    let flagged = dir.path().join("flagged.safetensors");
    let f = flagged.to_str().unwrap();
    let out = pitwall(&[
        "train",
        s,
        "--out",
        f,
        "--epochs",
        "1",
        "--frames",
        "300",
        "--no-history",
        "--smooth",
        "2",
        "--no-flip",
        "--side-correction",
        "0.1",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let info = pitwall(&["model", "info", "--json", f]);
    let meta: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    let settings = &meta["training"]["settings"];
    assert_eq!(settings["smooth_sigma_frames"], "2", "{meta}");
    assert_eq!(settings["side_correction"], "0.1", "{meta}");
    assert_eq!(settings["limit"], "300 frames", "{meta}");
    assert!(settings["augment"].as_str().unwrap().contains("flip: false"), "{meta}");
    let unflagged = weights(&pitwall::model::Model::load(&flagged).unwrap());
    assert!(unflagged != weights(&models[0]), "the flags changed nothing");
    let zero = pitwall(&["tracks", "--threads", "0"]);
    assert!(!zero.status.success());
    assert!(String::from_utf8_lossy(&zero.stderr).contains("--threads"));
}

#[test]
fn eval_exits_non_zero_when_criterion_1_fails_and_a_sweep_reports_every_speed() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("seeded.safetensors");
    let (m, ws) = (model.to_str().unwrap(), dir.path().join("ws"));
    assert!(pitwall(&["model", "init", "--seed", "1", "--out", m]).status.success());
    // An untrained network drives into the first wall it meets.
    let one = pitwall(&["eval", "--model", m, "--set-speed", "30", "--laps", "1", "--no-history"]);
    assert!(!one.status.success());
    let stderr = String::from_utf8_lossy(&one.stderr);
    assert!(stderr.contains("the model failed the protocol: collision in lap 1"), "{stderr}");
    let stdout = String::from_utf8_lossy(&one.stdout);
    let place = stdout.lines().find(|l| l.contains("lap 1: collision at")).unwrap_or_default();
    assert!(place.contains(" m (turn ") || place.contains(" m (straight"), "where: {stdout}");
    let ws = ws.to_str().unwrap();
    let sweep = |jobs: &str| {
        let out = pitwall(&[
            "eval",
            "--model",
            m,
            "--laps",
            "1",
            "--sweep",
            "20,30",
            "--jobs",
            jobs,
            "--json",
            "--workspace",
            ws,
        ]);
        // A sweep answers the question, whatever it is: it succeeds with no speed passing.
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let (serial, side_by_side) = (sweep("1"), sweep("2"));
    assert_eq!(serial["max_stable_speed_mph"], serde_json::Value::Null);
    let rows = serial["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["set_speed_mph"], 20.0);
    assert_eq!(rows[1]["verdict"]["reason"], "collision in lap 1");
    let incidents = rows[1]["incidents"].as_array().unwrap();
    let collision = incidents.iter().find(|i| i["kind"] == "collision").expect("placed");
    assert_eq!(collision["lap"], 1);
    assert!(collision["s_m"].as_f64().unwrap() >= 0.0 && collision["segment"].is_object());
    for (a, b) in rows.iter().zip(side_by_side["rows"].as_array().unwrap()) {
        assert_eq!((&a["laps"], &a["sim_s"]), (&b["laps"], &b["sim_s"]));
    }
    let history = std::fs::read_to_string(dir.path().join("ws/history.jsonl")).unwrap();
    assert_eq!(history.lines().count(), 4, "every run of both sweeps recorded");
    let zero = pitwall(&["eval", "--model", m, "--sweep", "20", "--jobs", "0"]);
    assert!(!zero.status.success());
}

#[test]
fn bench_runs_the_parts_asked_for_and_leaves_the_others_null() {
    let out = pitwall(&["bench", "--only", "render", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(report["render_fps_3cam"].as_f64().unwrap() > 0.0, "{report}");
    assert!(report["jpeg_1cam_ms_p50"].as_f64().unwrap() > 0.0, "{report}");
    for key in [
        "sim_realtime_factor",
        "infer_1_ms_p50",
        "link_unity_roundtrip_ms_p50",
        "eval_realtime_factor",
    ] {
        assert_eq!(report[key], serde_json::Value::Null, "{key} was not asked for");
    }
    let bad = pitwall(&["bench", "--only", "warp"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("warp"));
}
