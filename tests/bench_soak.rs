//! `pitwall bench --soak`: the shortest soak (one minute) runs the real drive loop and reports
//! what it measured, with its controls (a fixed redraw, the machine's CPU shares; Linux, where
//! CI runs). Its numbers are checked only for being measured and plausible here; the
//! limits (memory growth, no drops, steady p99) are judged on a quiet machine by hand.

use std::process::Command;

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
