//! The expert loop end to end, without a human, through the real `pitwall` binary: record an
//! expert lap, train a steering model, evaluate it on the 5-lap protocol, let the scripted
//! expert ride along with the model as the intervening human (DAgger: it labels every state the
//! model visits and takes over where the model strays), retrain on the aggregate, evaluate
//! again, and read the result off the workspace history.
//!
//! Measured on the 2-core CI machine (`lake`, 40 mph, centerline expert, 6 epochs at lr 1e-3,
//! the same numbers in the debug and release profiles):
//! - iteration 1 (984 expert frames): validation loss 0.00054 against 0.00102 for predicting
//!   the mean; the evaluation fails with a collision in lap 1;
//! - the ride-along lap: 989 frames, 18 takeovers;
//! - iteration 2 (1,973 frames): validation 0.00125 against 0.00744; all 5 laps without a
//!   collision, ALT 98.00 s, no edge excursion.
//! - Control (release, not run here): a second expert lap instead of the ride-along lap, the
//!   same epochs, also fails with a collision in lap 1. The aggregate helps because of what the
//!   expert labelled, not because there is twice the data.
//!
//! The longest test: most of its time is the two trainings and the passing evaluation.

use std::path::Path;
use std::process::Command;

use pitwall::recording::{ControlMode, Session};

fn pitwall(args: &[&str], dir: &Path) -> String {
    let out =
        Command::new(env!("CARGO_BIN_EXE_pitwall")).args(args).current_dir(dir).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    // `eval` exits 1 on a failed protocol, by design; the test judges from the history.
    assert!(
        out.status.success() || args[0] == "eval",
        "pitwall {args:?} failed: {stdout}\n{stderr}"
    );
    stdout
}

const DRIVE: [&str; 8] = ["--track", "lake", "--laps", "1", "--speed", "40", "--line", "center"];
const TRAIN: [&str; 6] = ["--epochs", "6", "--lr", "1e-3", "--side-correction", "0"];
const EVAL: [&str; 8] =
    ["--track", "lake", "--laps", "5", "--set-speed", "40", "--workspace", "ws"];

#[test]
fn dagger_on_the_models_own_failures_makes_the_retrained_model_pass() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let record = |extra: &[&str], out: &str| {
        let mut args = vec!["record", "--cameras", "center", "--out", out];
        args.extend(DRIVE);
        args.extend(extra);
        pitwall(&args, d)
    };
    let train = |sessions: &[&str], out: &str| {
        let mut args = vec!["train"];
        args.extend(sessions);
        args.extend(["--out", out]);
        args.extend(TRAIN);
        pitwall(&args, d)
    };
    let evaluate = |model: &str| {
        let mut args = vec!["eval", "--model", model];
        args.extend(EVAL);
        pitwall(&args, d)
    };

    record(&["--expert"], "ws/expert1");
    train(&["ws/expert1"], "ws/models/m1.safetensors");
    evaluate("ws/models/m1.safetensors");
    let ride_along = record(&["--model", "ws/models/m1.safetensors"], "ws/dagger1");
    assert!(ride_along.contains("interventions by the expert"), "{ride_along}");
    train(&["ws/expert1", "ws/dagger1"], "ws/models/m2.safetensors");
    evaluate("ws/models/m2.safetensors");

    // Every ride-along frame carries the expert's command (the label) and the model's.
    let session = Session::open(d.join("ws/dagger1")).unwrap();
    let records: Vec<_> = session.frames.iter().map(|f| f.record.clone().unwrap()).collect();
    assert!(records.len() > 900);
    assert!(records.iter().all(|r| r.expert_steering.is_some() && r.model_steering.is_some()));
    let taken_over: Vec<_> =
        records.iter().filter(|r| r.control == ControlMode::Intervention).collect();
    assert!(!taken_over.is_empty(), "the model strayed and the expert took over");
    assert!(
        taken_over
            .iter()
            .all(|r| r.intervention.is_some() && r.steering == r.expert_steering.unwrap())
    );
    let labelled: Vec<_> = session
        .frames
        .iter()
        .filter(|f| f.record.as_ref().is_some_and(|r| r.control == ControlMode::Dagger))
        .collect();
    assert!(!labelled.is_empty());
    // The label in driving_log.csv is the expert's command, not the model's that was executed.
    for f in &labelled {
        let r = f.record.as_ref().unwrap();
        assert!((f.steering - r.expert_steering.unwrap()).abs() < 1e-6, "frame {}", r.frame);
    }
    let tags = std::fs::read_to_string(d.join("ws/dagger1/edits.jsonl")).unwrap();
    assert!(tags.contains("\"before-intervention-1\"") && tags.contains("\"intervention-1\""));

    // The history ties the data to the models to the results.
    let doc: serde_json::Value =
        serde_json::from_str(&pitwall(&["history", "--workspace", "ws", "--json"], d)).unwrap();
    let entries = doc["entries"].as_array().unwrap();
    let kinds: Vec<_> = entries.iter().map(|e| e["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["session", "train", "eval", "session", "train", "eval"]);
    let dagger_session = &entries[3];
    assert_eq!(dagger_session["model"], "ws/models/m1.safetensors");
    assert!(dagger_session["interventions"].as_u64().unwrap() > 0);
    assert_eq!(entries[4]["training"]["sessions"].as_array().unwrap().len(), 2);

    let table = doc["iterations"].as_array().unwrap();
    assert_eq!(table.len(), 2, "{table:?}");
    let (first, second) = (&table[0], &table[1]);
    assert_eq!(first["model"], "ws/models/m1.safetensors");
    assert_eq!(first["pass"], false, "iteration 1 was measured to fail: {first}");
    assert_eq!(first["laps"], 1);
    assert_eq!(second["pass"], true, "iteration 2 was measured to pass: {second}");
    assert_eq!(second["max_stable_speed_mph"], 40.0);
    assert_eq!(second["laps"], 2);
    assert!(second["frames"].as_u64() > first["frames"].as_u64());
    assert_eq!(entries[5]["result"]["laps"].as_array().unwrap().len(), 5);
    assert!(entries[2]["result"]["verdict"]["reason"].as_str().unwrap().starts_with("collision"));
}
