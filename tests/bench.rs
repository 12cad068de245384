//! `pitwall bench` through the binary, its two checks in one test binary so that they run side
//! by side: the soak spends most of its real-time minute waiting for the simulator's next frame,
//! and the quick run keeps the cores busy meanwhile.
//!
//! - `pitwall bench --quick --json`: every part runs, and every key is a finite number that the
//!   README's Benchmarks section documents (and every key it documents is reported), so a part
//!   that fails, or a key added without its documentation, fails here.
//! - `pitwall bench --soak`: the shortest soak (one minute) runs the real drive loop and reports
//!   what it measured, with its controls (a fixed redraw, the machine's CPU shares; Linux, where
//!   CI runs). Its numbers are checked only for being measured and plausible, which they are by
//!   wide margins with the quick run beside it; the limits (memory growth, no drops, steady
//!   p99) are judged on a quiet machine by hand.

use std::collections::BTreeSet;
use std::process::Command;

/// The `snake_case` names in backticks in the README's Benchmarks section, with `_p99`-style
/// shorthands expanded against the key before them.
fn documented_keys() -> BTreeSet<String> {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md"))
        .expect("README.md");
    let start = readme.find("## Benchmarks").expect("a Benchmarks section");
    let section = &readme[start..];
    let end = section.find("### The convolution").expect("the convolution subsection");
    let mut keys = BTreeSet::new();
    let mut last = String::new();
    for (i, token) in section[..end].split('`').enumerate() {
        let is_name = token.contains('_')
            && token.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
        if i % 2 == 0 || !is_name {
            continue;
        }
        let key = match token.strip_prefix('_') {
            Some(suffix) => match last.rsplit_once('_') {
                Some((stem, _)) => format!("{stem}_{suffix}"),
                None => continue,
            },
            None => token.to_owned(),
        };
        last.clone_from(&key);
        keys.insert(key);
    }
    keys
}

#[test]
fn every_documented_key_is_measured_by_a_quick_bench() {
    let out = Command::new(env!("CARGO_BIN_EXE_pitwall"))
        .args(["bench", "--quick", "--json"])
        .output()
        .expect("run pitwall bench");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "pitwall bench --quick failed: {stderr}");
    let report: serde_json::Map<String, serde_json::Value> =
        serde_json::from_slice(&out.stdout).expect("one JSON object");
    let documented = documented_keys();
    let mut problems = Vec::new();
    for (key, value) in &report {
        if !value.as_f64().is_some_and(f64::is_finite) {
            problems.push(format!("{key} is {value}"));
        }
        if !documented.contains(key) {
            problems.push(format!("{key} is not in the README's Benchmarks section"));
        }
    }
    for key in documented.iter().filter(|k| !report.contains_key(*k)) {
        problems.push(format!("the README documents {key}, which bench does not report"));
    }
    assert!(problems.is_empty(), "{}\nstderr:\n{stderr}", problems.join("\n"));
}

#[test]
fn a_one_minute_soak_drives_records_and_reports_each_minute() {
    let out = Command::new(env!("CARGO_BIN_EXE_pitwall"))
        .args(["bench", "--soak", "60", "--json"])
        .output()
        .expect("the binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    let number = |k: &str| report[k].as_f64().unwrap_or_else(|| panic!("{k} in {report}"));
    assert!(number("rss_end_mib") > 10.0, "{report}");
    let received = number("frames_received");
    assert!(received > 400.0, "about 600 frames at 10 Hz: {report}");
    assert!(number("frames_simulated") >= received, "{report}");
    assert!(number("frames_recorded") > 300.0, "recorded from the second second: {report}");
    // Counted from the recorded frame times: every frame missing inside the recording is one
    // the drive screen never received or the recorder could not take.
    let lost = number("frames_simulated") - received + number("frames_not_recorded");
    assert!(number("frames_missing_in_recording") <= lost, "{report}");
    assert!(number("interventions") >= 3.0, "takeovers every six seconds: {report}");
    let minutes = report["minutes"].as_array().expect("per minute");
    assert_eq!(minutes.len(), 1, "{report}");
    assert!(minutes[0]["redraws"].as_u64().unwrap() > 100, "{report}");
    assert!(minutes[0]["key_to_sim_ms_p99"].as_f64().is_some(), "takeover keys reached the sim");
    // 48 keys a takeover, every six seconds from the sixth.
    assert!(minutes[0]["key_samples"].as_u64().unwrap() >= 12, "{report}");
    // Each screen's parts: the loop's hand-over, the painter's drawing and its write.
    for key in ["handover_ms_p99", "redraw_ms_p99", "paint_ms_p99"] {
        let ms = minutes[0][key].as_f64().unwrap_or_else(|| panic!("{key}: {report}"));
        assert!(ms > 0.0 && ms < 1000.0, "{key}: {report}");
    }
    let hop = minutes[0]["channel_hop_ms_p99"].as_f64().expect("the control was sampled");
    assert!(hop > 0.0 && hop < 1000.0, "a channel hop takes time, far under a second: {report}");
    if cfg!(target_os = "linux") {
        the_controls_were_measured(&minutes[0]);
    }
}

/// The CPU clocks and `/proc/stat` the controls read are Linux's.
fn the_controls_were_measured(minute: &serde_json::Value) {
    let ms = |k: &str| minute[k].as_f64().unwrap_or_else(|| panic!("{k} in {minute}"));
    // Four fixed redraws a second, each encoding the camera again: it works, so it takes time.
    for key in ["fixed_redraw_ms_p99", "fixed_redraw_cpu_ms_p99", "redraw_cpu_ms_p99"] {
        assert!(ms(key) > 0.0 && ms(key) < 1000.0, "{key}: {minute}");
    }
    let machine = &minute["machine"];
    for key in ["steal_pct", "other_processes_pct"] {
        let pct = machine[key].as_f64().unwrap_or_else(|| panic!("{key} in {minute}"));
        assert!((0.0..=100.0).contains(&pct), "{key}: {minute}");
    }
}
