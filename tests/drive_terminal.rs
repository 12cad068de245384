//! The drive, train and review screens in a real terminal: tmux runs `pitwall` with no arguments, keys are sent as
//! a user types them (tmux passes presses and auto-repeat only, so this exercises the keyboard
//! fallback), the pane is captured and read, and the recorded session is checked on disk.
//! Waits poll the pane for what should appear, with a deadline; nothing sleeps a fixed time
//! to let the program "get there".

mod common;
mod tmux_support;

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use tmux_support::Tmux;

fn speed(pane: &str) -> f64 {
    pane.lines()
        .find_map(|l| l.split('│').find(|c| c.contains(" mph ")).map(str::to_owned))
        .and_then(|cell| cell.split_whitespace().next().and_then(|v| v.parse().ok()))
        .unwrap_or(0.0)
}

fn recorded_frames(pane: &str) -> u64 {
    pane.split("REC ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

#[test]
fn drive_record_and_quit_in_a_real_terminal() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_pitwall");
    // `pitwall` with no arguments is the drive screen; the workspace defaults to ./recordings.
    let script = format!(
        "'{bin}'; echo \"exit=$?\"; stty -a | tr ' ' '\\n' | grep -x -e icanon -e -icanon -e echo -e -echo; sleep 60"
    );
    let tmux = Tmux::start(dir.path(), &script, "drive");
    let wait = Duration::from_secs(30);
    let pane = tmux.wait_for("the drive screen", wait, |p| {
        p.contains("built-in speedway") && p.contains("fps")
    });
    assert!(pane.contains("MANUAL") && pane.contains("not recording"), "{pane}");
    tmux.wait_for("the keyboard mode", wait, |p| p.contains("keys: repeat"));
    assert_eq!(tmux.display("#{alternate_on}"), "1", "the drive screen uses the alternate screen");

    tmux.hold("Up", 40);
    let pane = tmux.wait_for("the car to move", wait, |p| speed(p) > 5.0);
    assert!(pane.contains("key→sim") && !pane.contains("key→sim -"), "latency shown: {pane}");

    tmux.keys(&["r"]);
    tmux.wait_for("recording to start", wait, |p| p.contains("● REC"));
    tmux.hold("Up", 20);
    tmux.hold("Left", 30);
    tmux.wait_for("30 frames on disk", wait, |p| recorded_frames(p) >= 30);
    tmux.keys(&["?"]);
    tmux.wait_for("the help overlay", wait, |p| {
        p.contains("help: keys and buttons") && p.contains("Start or stop recording")
    });
    tmux.keys(&["?"]);
    tmux.keys(&["q"]);
    let pane = tmux.wait_for("pitwall to exit", wait, |p| p.contains("exit="));
    assert!(pane.contains("exit=0"), "{pane}");
    assert!(!pane.contains("built-in speedway"), "the drive screen is gone after quit: {pane}");
    let pane = tmux.wait_for("stty", wait, |p| p.contains("icanon") && p.contains("echo"));
    assert!(!pane.contains("-icanon") && !pane.contains("-echo"), "raw mode left on: {pane}");
    assert_eq!(tmux.display("#{alternate_on}"), "0", "left the alternate screen");
    assert_eq!(tmux.display("#{cursor_flag}"), "1", "cursor shown again");

    let sessions: Vec<_> = std::fs::read_dir(dir.path().join("recordings"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    assert_eq!(sessions.len(), 1, "{sessions:?}");
    // The finished recording is on record in the workspace history.
    let (history, _) = pitwall::eval::history::read(&dir.path().join("recordings"));
    assert!(
        matches!(&history[..], [pitwall::eval::history::Entry::Session { frames, .. }] if *frames > 0),
        "{history:?}"
    );
    let session = pitwall::recording::Session::open(&sessions[0]).unwrap();
    assert!(session.frames.len() >= 30, "{} frames", session.frames.len());
    assert!(
        session.frames.iter().all(pitwall::recording::FrameEntry::complete),
        "every frame has its images"
    );
    assert!(session.frames.iter().all(|f| f.images.iter().all(Option::is_some)), "three cameras");
    assert!(session.frames.iter().any(|f| f.throttle > 0.5), "throttle was recorded");
    assert!(session.frames.iter().any(|f| f.steering < -0.2), "the left turn was recorded");
    let info = session.info.as_ref().unwrap();
    assert_eq!(info.track.as_deref(), Some("speedway"));
    assert_eq!(info.simulator, "builtin");
    let sidecar = std::fs::read_to_string(sessions[0].join("frames.csv")).unwrap();
    assert!(
        sidecar.lines().skip(1).all(|l| l.split(',').nth(3) == Some("manual")),
        "who drove is recorded"
    );
}

/// The names of the threads of process `pid`, sorted, once they have stopped changing (the
/// renderer's pool and the gamepad's threads start shortly after the first frame).
fn settled_threads_of(pid: &str) -> Vec<String> {
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut last = common::thread_names(pid);
    loop {
        std::thread::sleep(Duration::from_millis(300));
        let now = common::thread_names(pid);
        if now == last || Instant::now() > deadline {
            return now;
        }
        last = now;
    }
}

/// Review opened from the drive screen is a screen of the same loop: the threads of the drive
/// screen serve it (no second terminal reader or gamepad thread), and leaving it leaves the
/// threads that ran before.
#[test]
fn review_from_the_drive_screen_keeps_the_drive_threads_in_a_real_terminal() {
    let dir = tempfile::tempdir().unwrap();
    common::write_session(&dir.path().join("recordings/20261221T090000Z_speedway"), 40);
    let bin = env!("CARGO_BIN_EXE_pitwall");
    let script = format!("'{bin}'; echo \"exit=$?\"; sleep 60");
    let tmux = Tmux::start(dir.path(), &script, "drive-review");
    let wait = Duration::from_secs(30);
    tmux.wait_for("the drive screen", wait, |p| p.contains("built-in speedway"));
    tmux.wait_for("the keyboard mode", wait, |p| p.contains("keys: repeat"));
    // The pane runs a shell, whose one child is pitwall.
    let shell = tmux.display("#{pane_pid}");
    let children = std::fs::read_to_string(format!("/proc/{shell}/task/{shell}/children")).unwrap();
    let pid = children.split_whitespace().next().expect("pitwall runs in the pane").to_owned();
    let before = settled_threads_of(&pid);
    assert!(before.iter().any(|t| t == "terminal-input"), "{before:?}");

    tmux.keys(&["Tab"]);
    tmux.wait_for("the picker", wait, |p| p.contains("review a session"));
    tmux.keys(&["Enter"]);
    tmux.wait_for("the review screen", wait, |p| {
        p.contains("pitwall review") && p.contains("frame 0/")
    });
    let during = settled_threads_of(&pid);
    assert!(during.iter().any(|t| t == "frame-loader"), "review's loader runs: {during:?}");
    for one in ["terminal-input", "tick"] {
        assert_eq!(during.iter().filter(|t| *t == one).count(), 1, "one {one}: {during:?}");
    }
    tmux.keys(&["Right", "Right"]);
    tmux.wait_for("review to follow the keys", wait, |p| p.contains("frame 2/"));

    tmux.keys(&["q"]);
    tmux.wait_for("the drive screen again", wait, |p| {
        p.contains("built-in speedway") && p.contains("back from review")
    });
    let after = settled_threads_of(&pid);
    assert_eq!(before, after, "the same threads before and after review");
    tmux.keys(&["q"]);
    let pane = tmux.wait_for("pitwall to exit", wait, |p| p.contains("exit="));
    assert!(pane.contains("exit=0"), "{pane}");
}

/// Review in tmux: open a recorded session, select a stretch and delete it, relabel another,
/// quit; reopen and find the edits; `pitwall export` applies them; the recording is untouched.
#[test]
fn review_delete_relabel_quit_and_reopen_in_a_real_terminal() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_pitwall");
    let session = dir.path().join("s1");
    let status = Command::new(bin)
        .args([
            "record",
            "--expert",
            "--track",
            "speedway",
            "--laps",
            "1",
            "--speed",
            "30",
            "--cameras",
            "all",
            "--out",
        ])
        .arg(&session)
        .status()
        .unwrap();
    assert!(status.success());
    let originals =
        ["driving_log.csv", "frames.csv"].map(|f| std::fs::read(session.join(f)).unwrap());
    let script = format!("'{bin}' review s1; echo \"exit=$?\"; sleep 60");
    let tmux = Tmux::start(dir.path(), &script, "review");
    let wait = Duration::from_secs(30);
    tmux.wait_for("the review screen", wait, |p| {
        p.contains("pitwall review │ s1") && p.contains("frame 0/")
    });
    // Frames 10..=20 deleted: one second in, mark, one second more, mark, delete.
    tmux.keys(&["Up", "i", "Up", "o", "x"]);
    tmux.wait_for("the delete", wait, |p| p.contains("undo: delete 10..21"));
    // Frames 50..=52 relabelled to steering 0.5.
    tmux.keys(&["g"]);
    tmux.keys(&["-l", "50"]);
    tmux.keys(&["Enter", "i", "Right", "Right", "o", "s"]);
    tmux.keys(&["-l", "0.5"]);
    tmux.keys(&["Enter"]);
    let pane = tmux.wait_for("the relabel", wait, |p| p.contains("undo: set 0.5 on 50..53"));
    assert!(pane.contains("rev 2"), "{pane}");
    tmux.keys(&["q"]);
    tmux.wait_for("review to exit", wait, |p| p.contains("exit=0"));
    drop(tmux);

    // Reopen: the journal is there, and undo would undo the relabel.
    let script = format!("'{bin}' review s1; echo \"exit=$?\"; sleep 60");
    let tmux = Tmux::start(dir.path(), &script, "review2");
    // Waited for whole: a capture can land while the first draw is still being written.
    tmux.wait_for("the review screen again, with its journal", wait, |p| {
        p.contains("pitwall review │ s1")
            && p.contains("rev 2")
            && p.contains("undo: set 0.5 on 50..53")
    });
    tmux.keys(&["q"]);
    tmux.wait_for("review to exit", wait, |p| p.contains("exit=0"));

    let out = dir.path().join("exported");
    let status =
        Command::new(bin).args(["export"]).arg(&session).arg("--out").arg(&out).status().unwrap();
    assert!(status.success());
    let exported = pitwall::recording::Session::open(&out).unwrap();
    let original = pitwall::recording::Session::open(&session).unwrap();
    assert_eq!(
        exported.frames.len(),
        original.frames.len() - 11,
        "the deleted frames are left out"
    );
    // Frame 50 of the session is row 39 of the export (11 rows before it were deleted).
    assert_eq!(exported.frames[39].steering, 0.5);
    assert_eq!(exported.frames[41].steering, 0.5);
    assert_eq!(
        ["driving_log.csv", "frames.csv"].map(|f| std::fs::read(session.join(f)).unwrap()),
        originals
    );
}

/// The train screen in tmux: from the drive screen, `t`, one epoch on a small real session,
/// start, wait for the run to finish, `L` loads the model, and the drive screen shows it.
#[test]
fn train_from_the_drive_screen_and_load_the_model_in_a_real_terminal() {
    let dir = tempfile::tempdir().unwrap();
    common::write_session(&dir.path().join("recordings").join("s1"), 40);
    let bin = env!("CARGO_BIN_EXE_pitwall");
    let script = format!("'{bin}'; echo \"exit=$?\"; sleep 60");
    let tmux = Tmux::start(dir.path(), &script, "train");
    let wait = Duration::from_secs(30);
    tmux.wait_for("the drive screen", wait, |p| p.contains("built-in speedway"));
    tmux.keys(&["t"]);
    // The workspace thread lists the sessions just after the screen opens.
    let pane = tmux.wait_for("the train screen's sessions", wait, |p| {
        p.contains("│ train │") && !p.contains("reading the workspace")
    });
    assert!(pane.contains("[x] s1") && pane.contains("40 frames"), "{pane}");
    // 10 -> 5 -> 3 -> 2 -> 1 epochs.
    tmux.keys(&["-", "-", "-", "-"]);
    tmux.wait_for("one epoch", wait, |p| p.contains("1 per stage"));
    tmux.keys(&["Enter"]);
    let pane = tmux.wait_for("the run to finish", Duration::from_mins(5), |p| {
        p.contains("finished") || p.contains("failed")
    });
    assert!(pane.contains("finished") && pane.contains("loss: steering"), "{pane}");
    tmux.keys(&["L"]);
    tmux.keys(&["Escape"]);
    let pane = tmux.wait_for("the model on the drive screen", wait, |p| {
        p.contains("model loaded: model-") && p.contains("│ speedway │")
    });
    assert!(!pane.contains("│ train │"), "{pane}");
    tmux.keys(&["q"]);
    tmux.wait_for("pitwall to exit", wait, |p| p.contains("exit=0"));
    let models: Vec<_> = std::fs::read_dir(dir.path().join("recordings").join("models"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(models.len(), 1, "one model and no checkpoint left: {models:?}");
    assert!(models[0].starts_with("model-") && models[0].ends_with(".safetensors"));
}

/// The executed steering of every recorded frame, with its time.
fn recorded_steering(workspace: &Path) -> Vec<(f64, f64)> {
    let session = std::fs::read_dir(workspace)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.join("frames.csv").exists())
        .expect("a session");
    let text = std::fs::read_to_string(session.join("frames.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (t, steering) = (col("t"), col("steering"));
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            (cells[t].parse().unwrap(), cells[steering].parse().unwrap())
        })
        .collect()
}

/// In tmux (presses and auto-repeats only) one tap of Left is one nudge of `tap_steer`, and a
/// key held the way a keyboard repeats it (a press, the 500 ms repeat delay, repeats every
/// 30 ms) reaches full lock after the delay plus `(1 - 2 tap_steer) / steer_rate`.
#[test]
fn a_tap_nudges_and_a_held_key_reaches_full_lock_in_the_documented_time_in_tmux() {
    let driving = pitwall::input::keymap::DrivingConfig::default();
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_pitwall");
    let tmux = Tmux::start(dir.path(), &format!("'{bin}' --workspace ws; sleep 30"), "keys");
    let wait = Duration::from_secs(30);
    tmux.wait_for("the drive screen", wait, |p| p.contains("fps") && p.contains("keys: repeat"));
    tmux.keys(&["r"]);
    tmux.wait_for("recording", wait, |p| recorded_frames(p) >= 5);
    tmux.keys(&["Left"]);
    let recorded = recorded_frames(&tmux.pane());
    tmux.wait_for("the tap to play out", wait, |p| recorded_frames(p) >= recorded + 20);
    let tap = recorded_steering(&dir.path().join("ws"));
    let peak = tap.iter().map(|(_, s)| s.abs()).fold(0.0, f64::max);
    assert!(
        peak > 0.0 && peak <= driving.tap_steer + 1e-6,
        "one tap moves the steering by at most tap_steer ({}): peak {peak}",
        driving.tap_steer
    );
    assert_eq!(tap.last().unwrap().1, 0.0, "and it lets go");

    tmux.keys(&["Left"]);
    std::thread::sleep(Duration::from_millis(500));
    tmux.hold("Left", 110);
    let recorded = recorded_frames(&tmux.pane());
    tmux.wait_for("the hold to be on disk", wait, |p| recorded_frames(p) >= recorded + 5);
    let hold: Vec<(f64, f64)> =
        recorded_steering(&dir.path().join("ws")).into_iter().skip(tap.len()).collect();
    let start = hold.iter().find(|(_, s)| *s < 0.0).expect("the press shows").0;
    let full = hold.iter().find(|(_, s)| *s <= -1.0 + 1e-9).expect("full lock is reached").0;
    let expected = 0.5 + (1.0 - 2.0 * driving.tap_steer) / driving.steer_rate;
    // Frames are 0.1 s apart, and tmux and a loaded machine add their own delays.
    assert!(
        (full - start - expected).abs() < 0.45,
        "full lock {:.2} s after the press, documented {expected:.2} s",
        full - start
    );
    tmux.keys(&["r"]);
    tmux.keys(&["q"]);
}

/// With the Unity sim and nothing connected: `p` says the sim cannot be paused from here (no
/// PAUSED badge), and a recording started and stopped with no frame leaves no session behind.
#[test]
fn with_no_unity_sim_connected_a_recording_leaves_nothing_and_pause_says_why() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_pitwall");
    let script = format!(
        "'{bin}' --sim udacity --listen 127.0.0.1:0 --workspace ws; echo \"exit=$?\"; sleep 30"
    );
    let tmux = Tmux::start(dir.path(), &script, "unity");
    let wait = Duration::from_secs(30);
    tmux.wait_for("the drive screen", wait, |p| p.contains("Unity (127.0.0.1"));
    tmux.keys(&["p"]);
    let pane = tmux.wait_for("the pause answer", wait, |p| p.contains("cannot be paused"));
    assert!(!pane.contains("PAUSED"), "{pane}");
    tmux.keys(&["r"]);
    tmux.wait_for("the recording", wait, |p| p.contains("recording into"));
    tmux.keys(&["r"]);
    tmux.wait_for("the empty session removed", wait, |p| p.contains("no frames recorded"));
    tmux.keys(&["q"]);
    tmux.wait_for("pitwall to exit", wait, |p| p.contains("exit=0"));
    let left: Vec<_> = std::fs::read_dir(dir.path().join("ws"))
        .map(|entries| entries.map(|e| e.unwrap().file_name()).collect())
        .unwrap_or_default();
    assert!(
        left.iter().all(|name| !name.to_string_lossy().ends_with("_udacity")),
        "no 0-frame session is left: {left:?}"
    );
}
