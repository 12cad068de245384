//! `pitwall bench --quick --json` through the binary: every part runs, and every key is a
//! finite number that the README's Benchmarks section documents (and every key it documents
//! is reported), so a part that fails, or a key added without its documentation, fails here.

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
