//! CLI paths through the real binary that the library tests do not reach: `train --resume`
//! after the process was killed mid-run (it ends with the weights of the run that was never
//! interrupted), and the ride-along's `--beta` (the expert's command executed on every frame
//! at 1, an out-of-range value refused by name).

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn pitwall<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_pitwall")).args(args).output().unwrap()
}

fn weights(path: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let bytes = std::fs::read(path).unwrap();
    let tensors = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let mut out: Vec<(String, Vec<u8>)> =
        tensors.tensors().into_iter().map(|(name, view)| (name, view.data().to_vec())).collect();
    out.sort();
    out
}

#[test]
fn train_resume_after_a_kill_ends_with_the_uninterrupted_runs_weights() {
    let dir = tempfile::tempdir().unwrap();
    let session = dir.path().join("s");
    common::write_session(&session, 200);
    let s = session.to_str().unwrap();
    let train = |out: &std::path::Path, extra: &[&str]| -> Vec<String> {
        let mut args =
            vec!["train", s, "--epochs", "4", "--seed", "3", "--threads", "1", "--no-history"];
        args.extend(["--out", out.to_str().unwrap()]);
        args.extend(extra);
        args.into_iter().map(str::to_owned).collect()
    };
    let straight = dir.path().join("straight.safetensors");
    let out = pitwall(&train(&straight, &[]));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let resumed = dir.path().join("resumed.safetensors");
    let checkpoint = dir.path().join("resumed.checkpoint.safetensors");
    let mut child = Command::new(env!("CARGO_BIN_EXE_pitwall"))
        .args(train(&resumed, &[]))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_mins(2);
    while !checkpoint.exists() {
        assert!(child.try_wait().unwrap().is_none(), "the run ended before its first checkpoint");
        assert!(Instant::now() < deadline, "no checkpoint after 2 minutes");
        std::thread::sleep(Duration::from_millis(20));
    }
    let still_running = child.try_wait().unwrap().is_none();
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(still_running, "killed mid-run, not after it");
    assert!(checkpoint.exists() && !resumed.exists(), "the killed run left its checkpoint only");

    let out = pitwall(&train(&resumed, &["--resume"]));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!checkpoint.exists(), "the completed run removes its checkpoint");
    let (a, b) = (weights(&straight), weights(&resumed));
    assert_eq!(a.len(), b.len());
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{name} differs from the uninterrupted run's");
    }
    // With no checkpoint there is nothing to resume, and it says so.
    let out = pitwall(&train(&dir.path().join("x.safetensors"), &["--resume"]));
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("checkpoint"));
}

#[test]
fn the_ride_along_at_beta_1_executes_the_experts_command_on_every_frame() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("seeded.safetensors");
    let m = model.to_str().unwrap();
    assert!(pitwall(&["model", "init", "--seed", "1", "--out", m]).status.success());
    let record = |beta: &str, out: &str| {
        pitwall(&[
            "record",
            "--model",
            m,
            "--beta",
            beta,
            "--speed",
            "40",
            "--cameras",
            "center",
            "--out",
            dir.path().join(out).to_str().unwrap(),
            "--no-history",
            "--json",
        ])
    };
    // Each frame's executed steering against the expert's (columns of frames.csv).
    let executed_is_experts = |session: &str| -> Vec<bool> {
        let sidecar = std::fs::read_to_string(dir.path().join(session).join("frames.csv")).unwrap();
        let mut lines = sidecar.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |name| header.iter().position(|h| *h == name).unwrap();
        let (expert, executed) = (col("expert_steering"), col("steering"));
        lines
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                f[expert] == f[executed]
            })
            .collect()
    };
    // With beta 1 the expert's command is executed on every frame: the lap is clean although
    // the untrained model would hit the first wall, and the model still decides on each.
    let out = record("1", "beta1");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let laps = doc["run"]["laps"].as_array().unwrap();
    assert_eq!(laps.len(), 1);
    assert_eq!(laps[0]["collisions"], 0, "{doc}");
    assert!(executed_is_experts("beta1").iter().all(|&e| e), "every frame the expert's");
    // With beta 0 the model's command is executed wherever the expert has not taken over.
    let out = record("0", "beta0");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let models = executed_is_experts("beta0").iter().filter(|&&e| !e).count();
    assert!(models > 20, "the model drove {models} frames");

    let bad = record("1.5", "bad");
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--beta 1.5 is out of range"));
}

#[test]
fn record_takes_a_sync_policy_and_refuses_a_bad_one_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let record = |extra: &[&str]| {
        let mut args = vec!["record", "--expert", "--track", "lake", "--speed", "40", "--cameras"];
        args.extend(["center", "--no-history", "--out", out.to_str().unwrap()]);
        args.extend(extra);
        pitwall(&args)
    };
    let refused = record(&["--sync-every=-1"]);
    assert!(!refused.status.success());
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("--sync-every") && stderr.contains("`-1`"), "{stderr}");
    let done = record(&["--sync-every", "never", "--no-lap-sync"]);
    assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
    let session = pitwall::recording::Session::open(&out).unwrap();
    assert!(session.len() > 100 && session.lock.is_none(), "a whole, closed session");
}
