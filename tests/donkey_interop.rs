//! Interop with donkeycar itself: donkeycar 5.3 from the package registry, in a virtualenv
//! this test makes (its base install: numpy, pillow, pandas; no TensorFlow). donkeycar's
//! `TubWriter` writes a tub with real JPEGs and deletes three records; pitwall reads it as
//! donkeycar's `Tub` iterates it, deletes and restores in its journal with the deletions landing
//! where donkeycar reads them, and exports the edited view as a tub that donkeycar reads record
//! for record. When the registry cannot be reached it fails under `CI=true` and elsewhere says
//! it skipped, past the harness's capture.

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use pitwall::recording::{Edit, FrameRange, Labels, Session};
use serde_json::Value;

const PACKAGES: [&str; 1] = ["donkeycar==5.3.0"];
const RECORDS: usize = 300;

fn python() -> Option<PathBuf> {
    static PYTHON: std::sync::OnceLock<Option<PathBuf>> = std::sync::OnceLock::new();
    PYTHON.get_or_init(|| common::python::venv("pyvenv-donkeycar53", &PACKAGES)).clone()
}

fn donkey(python: &Path, args: &[&str], tub: &Path) -> String {
    let out = Command::new(python)
        .arg(common::python::script("donkey_tub.py"))
        .arg(args[0])
        .arg(tub)
        .args(&args[1..])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "donkey_tub.py {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The records donkeycar's `Tub` iterates, and its `len()`.
fn donkey_records(python: &Path, tub: &Path) -> (Vec<Value>, u64) {
    let text = donkey(python, &["dump"], tub);
    let mut records: Vec<Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let len = records.pop().unwrap()["len"].as_u64().unwrap();
    (records, len)
}

fn indexes(records: &[Value]) -> BTreeSet<u64> {
    records.iter().map(|r| r["_index"].as_u64().unwrap()).collect()
}

fn pitwall(args: &[&str], path: &Path) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_pitwall"))
        .args(args)
        .arg(path)
        .arg("--json")
        .output()
        .unwrap();
    assert!(out.status.success(), "pitwall {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn pitwall_reads_edits_and_exports_tubs_as_donkeycar_reads_them() {
    let Some(python) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let tub = dir.path().join("tub");
    donkey(&python, &["write", &RECORDS.to_string()], &tub);
    let (records, len) = donkey_records(&python, &tub);
    let all: BTreeSet<u64> = (0..RECORDS as u64).collect();
    let deleted_by_donkey: BTreeSet<u64> = [5, 6, 7].into();
    assert_eq!(indexes(&records), &all - &deleted_by_donkey);

    // Read: info agrees with donkeycar's count, and every kept frame with its record.
    let info = pitwall(&["info"], &tub);
    assert_eq!(info["frames"], RECORDS);
    assert_eq!(info["kept_frames"], len);
    assert_eq!(info["times"], "record_stamps");
    assert_eq!(info["control"]["autonomous"], 30, "local_angle records are the pilot's");
    let mut session = Session::open(&tub).unwrap();
    assert!(session.warnings.is_empty(), "{:?}", session.warnings);
    let view = session.effective();
    let kept: Vec<_> = view.kept().collect();
    assert_eq!(kept.len(), records.len());
    for (frame, record) in kept.iter().zip(&records) {
        assert_eq!(frame.steering, record["user/angle"].as_f64().unwrap(), "{record}");
        assert_eq!(frame.throttle, record["user/throttle"].as_f64().unwrap(), "{record}");
        let entry = &session.frames[frame.index];
        let image = entry.images[0].as_ref().unwrap();
        assert!(image.path.ends_with(record["cam/image_array"].as_str().unwrap()));
        let model = entry.record.as_ref().unwrap().model_steering;
        assert_eq!(model, record["pilot/angle"].as_f64(), "{record}");
    }

    // Delete a range across two catalogs: donkeycar's Tub skips exactly those records too.
    session.edit(Edit::Delete { range: FrameRange::new(90, 140) }).unwrap();
    let (records, len) = donkey_records(&python, &tub);
    let deleted_here: BTreeSet<u64> = (90..140).collect();
    let expected = &(&all - &deleted_by_donkey) - &deleted_here;
    assert_eq!(indexes(&records), expected);
    assert_eq!(len, expected.len() as u64);

    // Undo, reopened: the records come back, donkeycar's own deletions stay.
    let mut session = Session::open(&tub).unwrap();
    assert_eq!(session.effective().kept().count(), expected.len());
    session.undo().unwrap();
    let (records, _) = donkey_records(&python, &tub);
    assert_eq!(indexes(&records), &all - &deleted_by_donkey);

    // Restoring what donkeycar deleted is an edit like any other.
    session.edit(Edit::Restore { range: FrameRange::new(0, 10) }).unwrap();
    let (records, _) = donkey_records(&python, &tub);
    assert_eq!(indexes(&records), all);

    // Export the edited view as a new tub: donkeycar reads it record for record, with the
    // relabelled steering, and the original catalogs are untouched.
    session.edit(Edit::Delete { range: FrameRange::new(200, 220) }).unwrap();
    let labels = Labels::Steering;
    session.edit(Edit::Set { range: FrameRange::new(250, 260), labels, value: 0.125 }).unwrap();
    let catalog = std::fs::read(tub.join("catalog_2.catalog")).unwrap();
    let out = dir.path().join("exported");
    let report = pitwall(&["export", "--format", "tub", "--out", out.to_str().unwrap()], &tub);
    assert_eq!(report["frames"], RECORDS - 20);
    let (exported, len) = donkey_records(&python, &out);
    assert_eq!(len, (RECORDS - 20) as u64);
    let view = Session::open(&tub).unwrap().effective();
    let kept: Vec<_> = view.kept().collect();
    assert_eq!(exported.len(), kept.len());
    for (n, (record, frame)) in exported.iter().zip(&kept).enumerate() {
        assert_eq!(record["_index"], n, "{record}");
        assert_eq!(record["user/angle"].as_f64().unwrap(), frame.steering, "{record}");
        assert_eq!(record["user/throttle"].as_f64().unwrap(), frame.throttle, "{record}");
        let name = record["cam/image_array"].as_str().unwrap();
        let image = image::open(out.join("images").join(name)).unwrap();
        assert_eq!((image.width(), image.height()), (160, 120));
    }
    let relabelled = exported.iter().filter(|r| r["user/angle"].as_f64() == Some(0.125)).count();
    assert!(relabelled >= 10, "{relabelled} relabelled records");
    assert_eq!(std::fs::read(tub.join("catalog_2.catalog")).unwrap(), catalog);
}
