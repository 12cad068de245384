//! The session format end to end: the recorder's files read back exactly, a writer killed
//! with SIGKILL leaves a whole session that can be resumed, a failing disk stops recording
//! without damage.

mod common;

use std::io::Write as _;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{frame, recorder, write_session};
use pitwall::recording::{
    DRIVING_LOG, FRAMES, IMG, LOCK, RecorderEvent, RecordingError, Session, TimeSource,
};
use pitwall::recording::{Recorder, clock::Civil};

#[test]
fn a_recording_reads_back_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("session");
    write_session(&path, 50);
    let session = Session::open(&path).unwrap();
    assert!(session.warnings.is_empty(), "{:?}", session.warnings);
    assert_eq!(session.len(), 50);
    assert_eq!(session.times, TimeSource::Sidecar);
    assert_eq!(session.info, Some(common::info(1_797_000_000_000)));
    assert!(session.lock.is_none(), "a finished recording is not marked in progress");
    for (i, f) in session.frames.iter().enumerate() {
        let want = frame(i as u64);
        // driving_log.csv holds single-precision labels, as the Unity sim writes them.
        assert_eq!(f.steering as f32, want.executed.steering as f32);
        assert_eq!(f.throttle as f32, want.executed.throttle as f32);
        assert_eq!(f.speed_mph as f32, want.speed_mph as f32);
        let r = f.record.as_ref().unwrap();
        assert_eq!(r.frame, i as u64);
        assert_eq!(r.t, (want.t * 1000.0).round() / 1000.0);
        assert_eq!(f.t, r.t);
        assert_eq!(r.control, want.control);
        assert_eq!(r.expert(), want.expert);
        assert_eq!(r.model_steering, want.model.map(|m| m.steering));
        assert_eq!(r.executed(), want.executed);
        assert_eq!(r.lap, want.lap);
        assert_eq!(r.lateral_offset_m, want.lateral_offset_m);
        assert_eq!(r.off_edge, want.off_edge);
        assert_eq!(r.intervention, want.intervention);
        for (slot, image) in f.images.iter().enumerate() {
            let image = image.as_ref().unwrap();
            assert!(image.present);
            assert_eq!(
                std::fs::read(&image.path).unwrap(),
                &want.jpeg[slot].as_ref().unwrap()[..],
                "the image bytes are the simulator's, untouched"
            );
        }
    }
    // The exact Udacity layout: relative IMG/ paths, the timestamp naming, no header.
    let log = std::fs::read_to_string(path.join(DRIVING_LOG)).unwrap();
    let first = log.lines().next().unwrap();
    let fields: Vec<&str> = first.split(',').collect();
    assert_eq!(fields.len(), 7);
    assert_eq!(
        fields[0],
        format!("IMG/center_{}.jpg", Civil::from_unix_ms(1_797_000_000_000).stamp())
    );
    assert_eq!(fields[1], fields[0].replace("center_", "left_"));
    assert!(!log.contains('\r') && !log.contains("center,left"));
}

#[test]
fn a_writer_killed_mid_recording_leaves_whole_frames_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_pitwall"))
        .args(["record", "--expert", "--track", "lake", "--laps", "50", "--speed", "40"])
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the child has written a few dozen frames, then SIGKILL it mid-stream.
    let deadline = Instant::now() + Duration::from_mins(2);
    loop {
        let rows = std::fs::read_to_string(out.join(DRIVING_LOG)).map_or(0, |t| t.lines().count());
        if rows >= 40 {
            break;
        }
        assert!(Instant::now() < deadline, "the recorder wrote only {rows} rows in 120 s");
        assert!(child.try_wait().unwrap().is_none(), "the recorder exited early");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();

    let session = Session::open(&out).unwrap();
    let killed_at = session.len();
    assert!(killed_at >= 40);
    assert!(session.lock.is_some(), "an interrupted session stays marked as being written");
    assert_eq!(session.lock.as_ref().unwrap().writer_alive(), Some(false));
    for (i, f) in session.frames.iter().enumerate() {
        assert!(f.complete(), "frame {i} lost an image");
        assert_eq!(f.record.as_ref().map(|r| r.frame), Some(i as u64), "frame {i}");
        let center = std::fs::read(&f.images[0].as_ref().unwrap().path).unwrap();
        image::load_from_memory(&center).expect("every committed image decodes whole");
    }

    let lap_before = session.frames.last().unwrap().record.as_ref().unwrap().lap.unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let resumed = Recorder::resume(&out, Box::new(move |e| drop(tx.send(e)))).unwrap();
    for i in 0..10 {
        resumed.submit(frame(i)).unwrap();
    }
    let status = resumed.finish().unwrap();
    assert_eq!(status.frames, killed_at as u64 + 10);
    assert!(matches!(rx.iter().last(), Some(RecorderEvent::Finished(_))));
    let session = Session::open(&out).unwrap();
    assert!(session.warnings.is_empty(), "{:?}", session.warnings);
    assert!(session.lock.is_none());
    assert_eq!(session.len(), killed_at + 10);
    let lap_after = session.frames[killed_at].record.as_ref().unwrap().lap;
    assert_eq!(lap_after, Some(lap_before + 1), "the resumed drive counts as a new lap");
    let times: Vec<f64> = session.frames.iter().map(|f| f.t).collect();
    assert!(times.windows(2).all(|w| w[1] > w[0]), "time runs on across the resume");
    let names: std::collections::HashSet<_> =
        session.frames.iter().map(|f| f.images[0].as_ref().unwrap().path.clone()).collect();
    assert_eq!(names.len(), session.len(), "image names stay unique");
}

#[test]
fn a_torn_last_line_is_dropped_with_a_warning_and_cut_on_resume() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("torn");
    write_session(&path, 12);
    let mut log = std::fs::OpenOptions::new().append(true).open(path.join(DRIVING_LOG)).unwrap();
    log.write_all(b"IMG/center_2026_01_01_00_00_0").unwrap();
    let mut side = std::fs::OpenOptions::new().append(true).open(path.join(FRAMES)).unwrap();
    side.write_all(b"12,1.2,0,manual,0.1,0.5,0,,,0.1,0.5,0,20.0,0.1,false,false\n13,1.3").unwrap();
    let session = Session::open(&path).unwrap();
    assert_eq!(session.len(), 12);
    assert!(session.warnings.iter().any(|w| w.contains("driving_log.csv line 13: incomplete")));
    assert!(session.warnings.iter().any(|w| w.contains("frames.csv line 15: incomplete")));

    let resumed = Recorder::resume(&path, Box::new(drop)).unwrap();
    resumed.submit(frame(12)).unwrap();
    resumed.finish().unwrap();
    let session = Session::open(&path).unwrap();
    assert!(session.warnings.is_empty(), "{:?}", session.warnings);
    assert_eq!(session.len(), 13);
    assert_eq!(session.frames[12].record.as_ref().unwrap().frame, 12);
}

#[test]
fn a_write_failure_stops_recording_and_damages_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("failing");
    let (recorder, events) = recorder(&path);
    for i in 0..5 {
        recorder.submit(frame(i)).unwrap();
    }
    // Wait until the five frames are on disk, then make IMG/ unusable (a file in its place).
    for event in &events {
        if let RecorderEvent::Progress(status) = event
            && status.frames == 5
        {
            break;
        }
    }
    std::fs::rename(path.join(IMG), path.join("IMG.away")).unwrap();
    std::fs::write(path.join(IMG), b"not a folder").unwrap();
    recorder.submit(frame(5)).unwrap();
    let failed = events.iter().find(|e| matches!(e, RecorderEvent::Failed(_))).unwrap();
    let RecorderEvent::Failed(message) = failed else { unreachable!() };
    assert!(message.contains("IMG/center_"), "the error names the file: {message}");
    // Once stopped, the recorder refuses frames and reports the error that stopped it.
    let mut refused = false;
    for i in 6..1000 {
        if recorder.submit(frame(i)).is_err() {
            refused = true;
            break;
        }
    }
    assert!(refused);
    let err = recorder.finish().unwrap_err();
    assert!(matches!(err, RecordingError::Io { .. }), "{err}");

    std::fs::remove_file(path.join(IMG)).unwrap();
    std::fs::rename(path.join("IMG.away"), path.join(IMG)).unwrap();
    let session = Session::open(&path).unwrap();
    assert!(session.warnings.is_empty(), "{:?}", session.warnings);
    assert_eq!(session.len(), 5);
    assert!(session.frames.iter().all(pitwall::recording::FrameEntry::complete));
    assert!(path.join(LOCK).exists(), "the stopped session is left resumable");
}

#[test]
fn a_new_recording_refuses_a_folder_that_holds_one() {
    let dir = tempfile::tempdir().unwrap();
    write_session(dir.path(), 2);
    let err = Recorder::create(dir.path(), &common::info(0), Box::new(drop)).unwrap_err();
    assert!(matches!(err, RecordingError::Exists { .. }), "{err}");
}

#[test]
fn a_sidecar_without_the_intervention_column_reads_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("session");
    write_session(&path, 50);
    let fresh = Session::open(&path).unwrap();
    let model_of = |i: usize| fresh.frames[i].record.as_ref().unwrap().model_file.clone();
    assert_eq!(model_of(3).as_deref(), Some("models/lap3.safetensors"), "the model per frame");
    assert_eq!(model_of(4), None, "none where no model ran");
    // A sidecar of the first format, without the intervention, model_file and s_m columns,
    // still reads.
    let sidecar = std::fs::read_to_string(path.join(FRAMES)).unwrap();
    let old: String =
        sidecar.lines().map(|l| l.rsplitn(4, ',').last().unwrap().to_owned() + "\n").collect();
    assert!(sidecar.lines().next().unwrap().ends_with(",intervention,model_file,s_m"));
    std::fs::write(path.join(FRAMES), old).unwrap();
    let reread = Session::open(&path).unwrap();
    assert!(reread.warnings.is_empty(), "{:?}", reread.warnings);
    assert!(reread.frames.iter().all(|f| f.record.as_ref().unwrap().intervention.is_none()));
    assert_eq!(
        reread.frames[7].record.as_ref().unwrap().steering,
        fresh.frames[7].record.as_ref().unwrap().steering
    );
    // Resuming it upgrades the sidecar first, so old and new rows read under one header.
    let (resumed, _events) = {
        let (tx, rx) = std::sync::mpsc::channel();
        let sink = Box::new(move |e| {
            let _ = tx.send(e);
        });
        (Recorder::resume(&path, sink).unwrap(), rx)
    };
    let placed = pitwall::recording::RecordedFrame { s_m: Some(421.5), ..frame(22) };
    resumed.submit(placed).unwrap();
    resumed.finish().unwrap();
    let upgraded = Session::open(&path).unwrap();
    assert!(upgraded.warnings.is_empty(), "{:?}", upgraded.warnings);
    assert_eq!(upgraded.len(), 51);
    assert_eq!(upgraded.frames[50].record.as_ref().unwrap().intervention, Some(2));
    assert_eq!(upgraded.frames[50].record.as_ref().unwrap().s_m, Some(421.5));
    assert_eq!(upgraded.frames[49].record.as_ref().unwrap().s_m, None);
    assert_eq!(upgraded.frames[21].record.as_ref().unwrap().intervention, None);
}

#[test]
fn a_kill_between_a_frames_images_and_its_rows_resumes_without_a_name_clash() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("session");
    // A session held by a writer that was killed: whole frames, the lock left behind.
    let (recorder, _events) = recorder(&path);
    for i in 0..5 {
        recorder.submit(frame(i)).unwrap();
    }
    let status = recorder.finish().unwrap();
    assert_eq!(status.frames, 5);
    pitwall::recording::Session::open(&path).unwrap();
    std::fs::write(path.join(LOCK), "pid = 4000000000\nstarted_at = \"2026-12-13T10:00:00Z\"\n")
        .unwrap();
    // ...after writing the next frame's images and before its rows: the names the resumed
    // writer's first frame takes (0.1 s after the last).
    let session = Session::open(&path).unwrap();
    let last = session.frames[4].images[0].as_ref().unwrap().path.clone();
    let name = last.file_name().unwrap().to_str().unwrap();
    let stamp = name.trim_start_matches("center_").trim_end_matches(".jpg");
    let next = Civil::from_unix_ms(Civil::parse_stamp(stamp).unwrap().unix_ms() + 100).stamp();
    for camera in ["center", "left"] {
        std::fs::write(path.join(IMG).join(format!("{camera}_{next}.jpg")), b"\xff\xd8torn")
            .unwrap();
    }
    let (tx, rx) = std::sync::mpsc::channel();
    let resumed = Recorder::resume(&path, Box::new(move |e| drop(tx.send(e)))).unwrap();
    for i in 0..3 {
        resumed.submit(frame(i)).unwrap();
    }
    let status = resumed.finish().unwrap();
    assert_eq!(status.frames, 8, "{:?}", rx.try_iter().collect::<Vec<_>>());
    let session = Session::open(&path).unwrap();
    assert_eq!(session.len(), 8);
    for (i, f) in session.frames.iter().enumerate() {
        let center = std::fs::read(&f.images[0].as_ref().unwrap().path).unwrap();
        image::load_from_memory(&center).unwrap_or_else(|e| panic!("frame {i}: {e}"));
    }
}
