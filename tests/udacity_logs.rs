//! Real Udacity-era `driving_log.csv` variants (the README's "Reading old data"), built as
//! fixtures with real JPEG files, and read the way a user bringing old data expects.

mod common;

use std::fmt::Write as _;
use std::path::Path;

use common::jpeg;
use pitwall::recording::{IMG, Session, TimeSource};

/// Writes `IMG/<name>` with real JPEG bytes.
fn put_image(dir: &Path, name: &str, seed: u32) {
    std::fs::create_dir_all(dir.join(IMG)).unwrap();
    std::fs::write(dir.join(IMG).join(name), jpeg(seed)).unwrap();
}

fn put_log(dir: &Path, text: &str) {
    std::fs::write(dir.join("driving_log.csv"), text).unwrap();
}

/// Stamps of a real Windows recording: irregular 68-150 ms intervals.
const STAMPS: [&str; 5] = [
    "2019_04_02_19_25_33_001",
    "2019_04_02_19_25_33_121",
    "2019_04_02_19_25_33_189",
    "2019_04_02_19_25_33_339",
    "2019_04_02_19_25_33_440",
];

#[test]
fn the_v2_windows_log_with_absolute_paths_and_dotnet_floats() {
    let dir = tempfile::tempdir().unwrap();
    let root = r"C:\Users\User\Documents\Self-Driving Car - deep learning\Track";
    let values = [
        "0,0,0,0",
        "-0.5000001,1,0,13.38052",
        "0.3465732,0.8,0,1.209574E-06",
        "0,0,1,30.19",
        "1.600606E-05,0,0,29.5",
    ];
    let mut log = String::new();
    for (i, (stamp, v)) in STAMPS.iter().zip(values).enumerate() {
        for cam in ["center", "left", "right"] {
            // Row 3's left image was lost.
            if !(i == 3 && cam == "left") {
                put_image(dir.path(), &format!("{cam}_{stamp}.jpg"), i as u32);
            }
        }
        let _ = writeln!(
            log,
            "{root}\\IMG\\center_{stamp}.jpg,{root}\\IMG\\left_{stamp}.jpg,{root}\\IMG\\right_{stamp}.jpg,{v}"
        );
    }
    put_log(dir.path(), &log);
    let s = Session::open(dir.path()).unwrap();
    assert_eq!(s.len(), 5);
    assert!(s.info.is_none());
    assert_eq!(s.frames[1].steering, -0.500_000_1);
    assert_eq!(s.frames[2].speed_mph, 1.209_574e-6);
    assert_eq!(s.frames[4].steering, 1.600_606e-5);
    assert_eq!(s.frames[3].brake, 1.0);
    let center = s.frames[0].images[0].as_ref().unwrap();
    assert!(center.present);
    assert_eq!(center.path, dir.path().join(IMG).join(format!("center_{}.jpg", STAMPS[0])));
    // The missing image is reported by row, the row is kept, and it is not complete.
    assert!(!s.frames[3].complete());
    assert!(s.frames.iter().enumerate().all(|(i, f)| f.complete() == (i != 3)));
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("1 of 5 rows have missing images") && w.contains("line 4")),
        "{:?}",
        s.warnings
    );
    // Times come from the file names.
    assert_eq!(s.times, TimeSource::FileNames);
    let t: Vec<f64> = s.frames.iter().map(|f| f.t).collect();
    assert_eq!(t, [0.0, 0.12, 0.188, 0.338, 0.439]);
}

#[test]
fn udacitys_sample_dataset_with_a_header_and_comma_space_separators() {
    let dir = tempfile::tempdir().unwrap();
    let mut log = "center,left,right,steering,throttle,brake,speed\r\n".to_owned();
    for (i, stamp) in ["2016_12_01_13_30_48_287", "2016_12_01_13_30_48_404"].iter().enumerate() {
        for cam in ["center", "left", "right"] {
            put_image(dir.path(), &format!("{cam}_{stamp}.jpg"), i as u32);
        }
        let _ = write!(
            log,
            "IMG/center_{stamp}.jpg, IMG/left_{stamp}.jpg, IMG/right_{stamp}.jpg, 0, 0, 0, 22.14829\r\n"
        );
    }
    put_log(dir.path(), &format!("\u{feff}{log}"));
    let s = Session::open(dir.path()).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(s.len(), 2);
    assert_eq!(s.frames[1].speed_mph, 22.148_29);
    assert_eq!(s.frames[1].line, 3);
    assert!(s.frames.iter().all(pitwall::recording::FrameEntry::complete));
    assert_eq!(s.frames[1].t, 0.117);
}

#[test]
fn macos_absolute_paths_resolve_by_basename_and_pandas_floats_parse() {
    let dir = tempfile::tempdir().unwrap();
    let stamp = "2019_01_05_10_00_00_000";
    for cam in ["center", "left", "right"] {
        put_image(dir.path(), &format!("{cam}_{stamp}.jpg"), 1);
    }
    put_log(
        dir.path(),
        &format!(
            "center,left,right,steering,throttle,brake,speed\n/Users/ar/Desktop/sample_data/IMG/center_{stamp}.jpg,/Users/ar/Desktop/sample_data/IMG/left_{stamp}.jpg,/Users/ar/Desktop/sample_data/IMG/right_{stamp}.jpg,0.45846850000000006,0.9,0.0,30.0"
        ),
    );
    let s = Session::open(dir.path()).unwrap();
    assert_eq!(s.len(), 1, "a foreign log without a final newline keeps its last row");
    assert_eq!(s.frames[0].steering, 0.458_468_500_000_000_06);
    assert!(s.frames[0].complete());
}

#[test]
fn literal_paths_outside_img_and_center_only_rows() {
    let dir = tempfile::tempdir().unwrap();
    let elsewhere = tempfile::tempdir().unwrap();
    let outside = elsewhere.path().join("center_2020_01_01_00_00_00_000.jpg");
    std::fs::write(&outside, jpeg(3)).unwrap();
    put_image(dir.path(), "center_2020_01_01_00_00_00_100.jpg", 4);
    put_log(
        dir.path(),
        &format!(
            "{},,,0.1,0.5,0,30\nIMG/center_2020_01_01_00_00_00_100.jpg,,,-0.1,0.5,0,30.5\n",
            outside.display()
        ),
    );
    let s = Session::open(dir.path()).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(s.frames[0].images[0].as_ref().unwrap().path, outside);
    assert!(
        s.frames.iter().all(|f| f.complete() && f.images[1].is_none() && f.images[2].is_none())
    );
    assert_eq!(s.frames[1].t, 0.1);
}

#[test]
fn bad_rows_are_skipped_with_their_line_and_the_rest_reads() {
    let dir = tempfile::tempdir().unwrap();
    put_image(dir.path(), "center_a.jpg", 0);
    put_log(
        dir.path(),
        "IMG/center_a.jpg,,,0.1,0.5,0,30\nIMG/center_a.jpg,,,abc,0.5,0,30\n\nIMG/center_a.jpg,,,0.2,0.5,0\nIMG/center_a.jpg,,,-0,25,0,5,0,12,5\n",
    );
    let s = Session::open(dir.path()).unwrap();
    assert_eq!(s.len(), 2);
    assert_eq!(
        (s.frames[1].steering, s.frames[1].throttle, s.frames[1].speed_mph),
        (-0.25, 0.5, 12.5),
        "comma decimals"
    );
    assert!(
        s.warnings.iter().any(|w| w.contains("line 2: steering `abc` is not a number")),
        "{:?}",
        s.warnings
    );
    assert!(
        s.warnings.iter().any(|w| w.contains("line 4: expected 4 numbers")),
        "{:?}",
        s.warnings
    );
    // No stamps in these names: times are assumed, and the session says so.
    assert_eq!(s.times, TimeSource::Assumed { rate_hz: 10.0 });
}

#[test]
fn a_folder_without_a_log_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let err = Session::open(dir.path()).unwrap_err().to_string();
    assert!(err.contains("not a recording (no driving_log.csv"), "{err}");
    let bad = tempfile::tempdir().unwrap();
    put_log(bad.path(), "IMG/c.jpg,,,0,0,0,0\n");
    std::fs::write(bad.path().join("session.toml"), "simulator = 3\n").unwrap();
    let err = Session::open(bad.path()).unwrap_err().to_string();
    assert!(err.contains("session.toml") && err.contains("simulator"), "{err}");
}
