//! Practice from a failure in a real terminal: an untrained model fails its evaluation on the
//! drive screen, `P` puts the car back before the collision with the model driving and the
//! recording on, the tries go round, `P` stops, and the session on disk holds the practice
//! frames tagged with the failure's number.

mod common;
mod tmux_support;

use std::time::Duration;

use tmux_support::Tmux;

/// The number of the latest try the event log shows ("try 3: collided ...").
fn latest_try(pane: &str) -> u32 {
    pane.split("try ")
        .skip(1)
        .filter_map(|rest| rest.split(':').next()?.parse().ok())
        .max()
        .unwrap_or(0)
}

#[test]
fn a_failing_evaluation_then_p_records_practice_frames_in_a_real_terminal() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_pitwall");
    let model = dir.path().join("seeded.safetensors");
    let init = std::process::Command::new(bin)
        .args(["model", "init", "--seed", "1", "--out", model.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(init.status.success(), "{}", String::from_utf8_lossy(&init.stderr));
    let script = format!("'{bin}' --model '{}'; echo \"exit=$?\"; sleep 60", model.display());
    let tmux = Tmux::start(dir.path(), &script, "practice");
    let wait = Duration::from_secs(30);
    tmux.wait_for("the model", wait, |p| p.contains("model loaded: seeded"));
    // An untrained network drives into the first wall it meets.
    tmux.keys(&["e"]);
    let pane =
        tmux.wait_for("the verdict", Duration::from_mins(1), |p| p.contains("evaluation FAIL"));
    assert!(pane.contains("collision in lap 1"), "{pane}");
    tmux.keys(&["P"]);
    // The event log shows its last lines only: the tries soon scroll "practising #1" away.
    let pane = tmux.wait_for("two tries", Duration::from_mins(1), |p| latest_try(p) >= 2);
    assert!(pane.contains("REC"), "practice records: {pane}");
    tmux.keys(&["P"]);
    tmux.wait_for("practice to stop", wait, |p| p.contains("practice of #"));
    tmux.wait_for("the recording to close", wait, |p| p.contains("recording closed"));
    tmux.keys(&["q"]);
    tmux.wait_for("pitwall to exit", wait, |p| p.contains("exit=0"));

    let workspace = dir.path().join("recordings");
    let mut practised = Vec::new();
    for entry in std::fs::read_dir(&workspace).unwrap() {
        let path = entry.unwrap().path();
        if !path.join("frames.csv").exists() {
            continue;
        }
        let session = pitwall::recording::Session::open(&path).unwrap();
        let view = session.effective();
        let tagged =
            view.frames.iter().filter(|f| f.tags.iter().any(|t| t.starts_with("practice-")));
        practised.push((path.clone(), session.frames.len(), tagged.count()));
    }
    // The evaluation's own recording, and practice's, whose every frame is a try's.
    let practice = practised.iter().find(|(_, _, tagged)| *tagged > 0);
    let (path, frames, tagged) = practice.unwrap_or_else(|| panic!("{practised:?}"));
    assert!(*frames >= 10 && tagged == frames, "{}: {tagged} of {frames}", path.display());
    let info = pitwall::recording::Session::open(path).unwrap().info.unwrap();
    assert_eq!(info.cameras.len(), 3, "practice records the three cameras");
}
