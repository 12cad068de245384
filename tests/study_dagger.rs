//! DAgger studies: the plan's rounds and the expert arm at equal frames, a ride-along study end
//! to end through the binary, and a longer expert drive beginning with the shorter one.

mod study_support;

use std::path::{Path, PathBuf};

use pitwall::study::plan::Amount;
use pitwall::study::{Study, cells};

use study_support::{parse_err, pitwall, read};

#[test]
fn a_dagger_study_plans_rounds_and_the_expert_arm_at_equal_frames() {
    let study = Study::parse(include_str!("fixtures/tiny-dagger.toml"), "tiny-dagger").unwrap();
    let plan = cells(&study, 1700.0);
    let amounts: Vec<Amount> = plan.iter().map(|c| c.amount).collect();
    assert_eq!(
        amounts,
        [
            Amount::Dagger { expert_laps: 1, round: 0 },
            Amount::Dagger { expert_laps: 1, round: 1 },
            Amount::ExpertMatching { round: 1 },
        ]
    );
    // One expert recording, long enough for the expert arm to match every round's frames.
    assert!(plan.iter().all(|c| c.data_key == plan[0].data_key && c.record_laps == 3));
    let text = include_str!("fixtures/tiny-dagger.toml");
    let message = parse_err(&text.replace("ride_along_laps = 1", "ride_along_laps = 2"));
    assert!(message.contains("`dagger.ride_along_laps` is 2"), "{message}");
    let message = parse_err(&text.replace("iterations = 1", "iterations = 0"));
    assert!(message.contains("`dagger.iterations`"), "{message}");
}

#[test]
fn a_dagger_study_rides_along_and_matches_frames_end_to_end() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("dagger");
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tiny-dagger.toml");
    let out = pitwall()
        .arg("study")
        .arg(fixture)
        .arg("--out")
        .arg(&dir)
        .args(["--jobs", "2", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let cells = dir.join("cells");
    let folder = |prefix: &str| {
        std::fs::read_dir(&cells)
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| p.file_name().unwrap().to_string_lossy().starts_with(prefix))
            .unwrap_or_else(|| panic!("no {prefix} cell"))
    };
    // Round 0's model drove the lap the expert labelled: that is round 1's new data.
    let ride = folder("30mph-dagger1-round0").join("ride-along");
    let frames = read(&ride.join("frames.csv"));
    assert!(
        frames.lines().skip(1).all(|l| l.contains(",dagger,") || l.contains(",intervention,")),
        "{frames}"
    );
    let train = |prefix: &str| -> serde_json::Value {
        serde_json::from_str(&read(&folder(prefix).join("train.json"))).unwrap()
    };
    let round1 = train("30mph-dagger1-round1");
    assert_eq!(round1["report"]["sessions"].as_array().unwrap().len(), 2);
    let expert = train("30mph-expert-round1");
    assert_eq!(expert["report"]["sessions"].as_array().unwrap().len(), 1);
    let (d, e) = (round1["frames"].as_u64().unwrap(), expert["frames"].as_u64().unwrap());
    assert_eq!(d, e, "the expert arm trains on as many frames as the DAgger arm");
    let md = read(&dir.join("results.md"));
    assert!(md.contains("| DAgger: 1 lap + 1 rounds at 30 mph |"), "{md}");
    assert!(md.contains("| expert, frames of DAgger round 1 at 30 mph |"), "{md}");
    assert!(dir.join("plots/speed-vs-frames.png").exists());
}

/// What the recording keys rest on: a longer drive's first laps are the shorter drive, frame for
/// frame, so every amount of data can train on a prefix of one recording.
#[test]
fn a_longer_expert_drive_begins_with_the_shorter_one_frame_for_frame() {
    let tmp = tempfile::tempdir().unwrap();
    let record = |laps: &str, out: &Path| {
        let status = pitwall()
            .args(["record", "--expert", "--track", "lake", "--speed", "30", "--seed", "3"])
            .args(["--cameras", "center", "--no-history", "--laps", laps, "--out"])
            .arg(out)
            .output()
            .unwrap();
        assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
    };
    let (short, long) = (tmp.path().join("one"), tmp.path().join("two"));
    record("1", &short);
    record("2", &long);
    let rows =
        |dir: &Path| read(&dir.join("frames.csv")).lines().map(str::to_owned).collect::<Vec<_>>();
    let (a, b) = (rows(&short), rows(&long));
    assert!(b.len() > a.len() + 1000, "{} and {} rows", a.len(), b.len());
    assert_eq!(a[..], b[..a.len()], "the sidecars' common rows");
    let images = |dir: &Path| {
        let mut names: Vec<PathBuf> =
            std::fs::read_dir(dir.join("IMG")).unwrap().map(|e| e.unwrap().path()).collect();
        names.sort();
        names
    };
    let (ia, ib) = (images(&short), images(&long));
    for (x, y) in ia.iter().zip(&ib) {
        assert_eq!(std::fs::read(x).unwrap(), std::fs::read(y).unwrap(), "{}", x.display());
    }
}
