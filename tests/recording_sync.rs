//! When the writer makes a recording durable (`SyncPolicy`): exactly at the policy's boundaries
//! in frame time and at laps, everything at close, and a session cut at any sync point (what a
//! power cut leaves: the files as they were at the last sync) reads back whole and resumes.

mod common;

use std::path::Path;
use std::sync::mpsc::{Receiver, channel};
use std::time::Duration;

use common::{frame, info};
use pitwall::recording::{
    DRIVING_LOG, FRAMES, Recorder, RecorderEvent, RecorderStatus, Session, SyncPolicy,
};

/// Records `frames` synthetic frames (10 Hz; `frame(i)` is in lap i / 40) under `sync`, and
/// returns the writer's progress reports and its final status.
fn record(dir: &Path, frames: u64, sync: SyncPolicy) -> (Vec<RecorderStatus>, RecorderStatus) {
    let (tx, rx) = channel();
    let sink = Box::new(move |e| drop(tx.send(e)));
    let recorder = Recorder::create_synced(dir, &info(1_797_000_000_000), sink, sync).unwrap();
    for i in 0..frames {
        recorder.submit(frame(i)).unwrap();
    }
    let status = recorder.finish().unwrap();
    (progress_of(&rx), status)
}

fn progress_of(events: &Receiver<RecorderEvent>) -> Vec<RecorderStatus> {
    events
        .try_iter()
        .filter_map(|e| match e {
            RecorderEvent::Progress(s) => Some(s),
            _ => None,
        })
        .collect()
}

/// The frame counts at which the writer synced: where `durable_frames` changed.
fn sync_points(progress: &[RecorderStatus]) -> Vec<u64> {
    let mut points = Vec::new();
    let mut durable = 0;
    for status in progress {
        assert!(status.durable_frames >= durable, "durable frames went back: {progress:?}");
        if status.durable_frames != durable {
            assert_eq!(status.durable_frames, status.frames, "a sync covers every frame written");
            points.push(status.durable_frames);
            durable = status.durable_frames;
        }
    }
    points
}

fn policy(every_s: Option<f64>, at_laps: bool) -> SyncPolicy {
    SyncPolicy { every: every_s.map(Duration::from_secs_f64), at_laps }
}

#[test]
fn the_default_syncs_every_second_of_driving_and_at_each_lap() {
    let dir = tempfile::tempdir().unwrap();
    let (progress, status) = record(&dir.path().join("s"), 45, SyncPolicy::default());
    // Frame 10 is at 1.0 s: frames 0..=10 are on disk once it is written; frame 40 (4.0 s) also
    // opens lap 2.
    assert_eq!(sync_points(&progress), [11, 21, 31, 41]);
    assert_eq!((status.frames, status.durable_frames), (45, 45), "all of it at close");
}

#[test]
fn the_syncs_follow_the_policy_s_period_and_its_laps() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (policy(Some(2.5), false), vec![26, 51, 76]),
        (policy(Some(2.5), true), vec![26, 41, 66]),
        (policy(None, true), vec![41]),
        (policy(None, false), vec![]),
        (policy(Some(0.0), false), (1..=80).collect()),
    ];
    for (i, (sync, want)) in cases.into_iter().enumerate() {
        let (progress, status) = record(&dir.path().join(format!("s{i}")), 80, sync);
        assert_eq!(sync_points(&progress), want, "{sync:?}");
        assert_eq!(status.durable_frames, 80, "{sync:?}: everything at close");
    }
}

/// The session's two row files cut to their first `frames` rows, as the last sync left them,
/// with the images of later frames gone.
fn cut_at(source: &Path, dest: &Path, frames: usize) {
    let session = Session::open(source).unwrap();
    copy_dir(source, dest);
    for name in [DRIVING_LOG, FRAMES] {
        let text = std::fs::read_to_string(source.join(name)).unwrap();
        let header = usize::from(name == FRAMES);
        let kept: String =
            text.split_inclusive('\n').take(frames + header).collect::<Vec<_>>().concat();
        std::fs::write(dest.join(name), kept).unwrap();
    }
    for later in &session.frames[frames..] {
        for image in later.images.iter().flatten() {
            std::fs::remove_file(dest.join("IMG").join(image.path.file_name().unwrap())).unwrap();
        }
    }
    // The lock of the writer that was running at the cut.
    std::fs::write(
        dest.join(pitwall::recording::LOCK),
        "pid = 4000000000\nstarted_at = \"2026-12-13T10:00:00Z\"\n",
    )
    .unwrap();
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &to.join(entry.file_name()));
        } else {
            std::fs::copy(entry.path(), to.join(entry.file_name())).unwrap();
        }
    }
}

#[test]
fn a_session_cut_at_any_sync_point_reads_back_whole_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let source = dir.path().join("source");
    let (progress, _) = record(&source, 45, SyncPolicy::default());
    let whole = Session::open(&source).unwrap();
    let points = sync_points(&progress);
    assert!(!points.is_empty());
    for &point in &points {
        let cut = dir.path().join(format!("cut{point}"));
        cut_at(&source, &cut, point as usize);
        let session = Session::open(&cut).unwrap();
        assert!(session.warnings.is_empty(), "cut at {point}: {:?}", session.warnings);
        assert_eq!(session.len() as u64, point);
        for (got, want) in session.frames.iter().zip(&whole.frames) {
            assert!(got.complete(), "cut at {point}: frame at line {} lacks an image", got.line);
            assert_eq!((got.t, got.steering, &got.record), (want.t, want.steering, &want.record));
        }
        let resumed = Recorder::resume(&cut, Box::new(drop)).unwrap();
        resumed.submit(frame(0)).unwrap();
        assert_eq!(resumed.finish().unwrap().frames, point + 1, "cut at {point}: resumed");
        assert_eq!(Session::open(&cut).unwrap().len() as u64, point + 1);
    }
}
