//! The edit layer: every edit kind, undo and redo across reopening, export equal to the
//! effective view, and the original files byte-identical afterwards.

#![expect(clippy::needless_range_loop, reason = "the tests index several columns by frame number")]

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::write_session;
use pitwall::recording::export::export;
use pitwall::recording::{Edit, FrameRange, Labels, RecordingError, Session, Smoothing};

fn steering(s: &Session) -> Vec<f64> {
    s.effective().frames.iter().map(|f| f.steering).collect()
}

fn base(s: &Session) -> Vec<f64> {
    s.frames.iter().map(|f| f.steering).collect()
}

fn r(start: usize, end: usize) -> FrameRange {
    FrameRange::new(start, end)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

/// Every file under `dir` with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

#[test]
fn each_edit_kind_changes_exactly_its_range() {
    let dir = tempfile::tempdir().unwrap();
    write_session(dir.path(), 100);
    let mut s = Session::open(dir.path()).unwrap();
    let orig = base(&s);

    s.edit(Edit::Delete { range: r(10, 20) }).unwrap();
    s.edit(Edit::Restore { range: r(15, 20) }).unwrap();
    let view = s.effective();
    let deleted: Vec<usize> = view.frames.iter().filter(|f| f.deleted).map(|f| f.index).collect();
    assert_eq!(deleted, (10..15).collect::<Vec<_>>());
    assert_eq!(view.kept().count(), 95);

    s.edit(Edit::Set { range: r(30, 35), labels: Labels::Steering, value: 0.2 }).unwrap();
    s.edit(Edit::Scale { range: r(40, 50), labels: Labels::Steering, factor: 0.5 }).unwrap();
    s.edit(Edit::Offset { range: r(50, 60), labels: Labels::Both, delta: 0.9 }).unwrap();
    let st = steering(&s);
    let view = s.effective();
    for i in 0..100 {
        let want = match i {
            30..35 => 0.2,
            40..50 => orig[i] * 0.5,
            50..60 => (orig[i] + 0.9).min(1.0),
            _ => orig[i],
        };
        assert!(close(st[i], want), "frame {i}: {} vs {want}", st[i]);
        let throttle = s.frames[i].throttle;
        let want_throttle =
            if (50..60).contains(&i) { (throttle + 0.9).min(1.0) } else { throttle };
        assert!(close(view.frames[i].throttle, want_throttle), "throttle {i}");
        assert_eq!(view.frames[i].relabelled, (30..35).contains(&i) || (40..60).contains(&i));
    }

    // Interpolate: a straight line between the ends of the range.
    s.edit(Edit::Interpolate { range: r(70, 75), labels: Labels::Steering }).unwrap();
    let st = steering(&s);
    let (a, b) = (orig[70], orig[74]);
    for i in 70..75 {
        assert!(close(st[i], a + (b - a) * (i - 70) as f64 / 4.0), "frame {i}");
    }

    // Shift: frame i takes frame i + 2's label; past the end, the last label.
    s.edit(Edit::Shift { range: r(90, 100), labels: Labels::Steering, frames: 2 }).unwrap();
    let st = steering(&s);
    for i in 90..100 {
        assert!(close(st[i], orig[(i + 2).min(99)]), "frame {i}");
    }
    assert!(close(st[89], orig[89]));

    // Tags.
    s.edit(Edit::Tag { range: r(0, 5), tag: "wobble".into() }).unwrap();
    s.edit(Edit::Untag { range: r(3, 5), tag: "wobble".into() }).unwrap();
    let view = s.effective();
    let tagged: Vec<usize> =
        view.frames.iter().filter(|f| !f.tags.is_empty()).map(|f| f.index).collect();
    assert_eq!(tagged, [0, 1, 2]);
    assert_eq!(s.journal.revision(), 9, "one revision per edit");
}

#[test]
fn smoothing_uses_neighbours_but_writes_only_the_range() {
    let dir = tempfile::tempdir().unwrap();
    write_session(dir.path(), 40);
    let mut s = Session::open(dir.path()).unwrap();
    // A step to smooth: 0 before frame 20, 0.6 from it.
    s.edit(Edit::Set { range: r(0, 20), labels: Labels::Steering, value: 0.0 }).unwrap();
    s.edit(Edit::Set { range: r(20, 40), labels: Labels::Steering, value: 0.6 }).unwrap();
    s.edit(Edit::Smooth {
        range: r(19, 21),
        labels: Labels::Steering,
        smoothing: Smoothing::MovingAverage { window: 3 },
    })
    .unwrap();
    let st = steering(&s);
    assert!(close(st[18], 0.0) && close(st[21], 0.6), "outside the range nothing moves");
    assert!(close(st[19], 0.2) && close(st[20], 0.4), "{} {}", st[19], st[20]);

    s.journal.undo().unwrap();
    s.edit(Edit::Smooth {
        range: r(0, 40),
        labels: Labels::Steering,
        smoothing: Smoothing::Gaussian { sigma: 2.0 },
    })
    .unwrap();
    let st = steering(&s);
    assert!(st.windows(2).all(|w| w[1] >= w[0] - 1e-12), "a smoothed step stays monotonic");
    assert!(st[17] > 0.0 && st[22] < 0.6 && close(st[0], 0.0) && close(st[39], 0.6));
    assert!((st[19] + st[20] - 0.6).abs() < 1e-9, "symmetric about the step");
}

#[test]
fn undo_and_redo_survive_reopening() {
    let dir = tempfile::tempdir().unwrap();
    write_session(dir.path(), 30);
    let mut s = Session::open(dir.path()).unwrap();
    let orig = base(&s);
    s.edit(Edit::Set { range: r(0, 10), labels: Labels::Steering, value: 0.5 }).unwrap();
    s.edit(Edit::Delete { range: r(20, 30) }).unwrap();
    assert_eq!(s.journal.undo().unwrap(), Some(3), "the undo is revision 3");
    let mut s = Session::open(dir.path()).unwrap();
    assert_eq!(s.effective().kept().count(), 30, "the delete stays undone after reopening");
    assert!(close(steering(&s)[0], 0.5));
    assert_eq!(s.journal.redoable(), Some(&Edit::Delete { range: r(20, 30) }));
    assert_eq!(s.journal.redo().unwrap(), Some(4));
    let mut s = Session::open(dir.path()).unwrap();
    assert_eq!(s.effective().kept().count(), 20);
    s.journal.undo().unwrap();
    s.journal.undo().unwrap();
    assert_eq!(s.journal.undo().unwrap(), None, "nothing left to undo");
    assert_eq!(steering(&s), orig);
    // A new edit after undo discards the redo history.
    s.edit(Edit::Scale { range: r(0, 30), labels: Labels::Steering, factor: 2.0 }).unwrap();
    assert_eq!(s.journal.redo().unwrap(), None);
    let s = Session::open(dir.path()).unwrap();
    assert_eq!(s.journal.revision(), 7);
    assert!(close(steering(&s)[5], (orig[5] * 2.0).clamp(-1.0, 1.0)));
}

#[test]
fn export_equals_the_effective_view_and_originals_stay_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("session");
    write_session(&src, 60);
    let before = snapshot(&src);
    let mut s = Session::open(&src).unwrap();
    s.edit(Edit::Delete { range: r(5, 15) }).unwrap();
    s.edit(Edit::Offset { range: r(20, 40), labels: Labels::Steering, delta: -0.1 }).unwrap();
    s.edit(Edit::Set { range: r(50, 60), labels: Labels::Throttle, value: 0.0 }).unwrap();
    let out = dir.path().join("export");
    let report = export(&s, &out).unwrap();
    assert_eq!((report.frames, report.deleted, report.revision), (50, 10, 3));

    let mut after = snapshot(&src);
    assert!(after.remove(&src.join("edits.jsonl")).is_some());
    assert_eq!(before, after, "no data file changed; only the journal was added");

    let exported = Session::open(&out).unwrap();
    assert!(exported.warnings.is_empty(), "{:?}", exported.warnings);
    let view = s.effective();
    let kept: Vec<_> = view.kept().collect();
    assert_eq!(exported.len(), kept.len());
    for (e, k) in exported.frames.iter().zip(&kept) {
        let orig = &s.frames[k.index];
        assert_eq!(e.steering as f32, k.steering as f32);
        assert_eq!(e.throttle as f32, k.throttle as f32);
        assert_eq!(e.speed_mph as f32, orig.speed_mph as f32);
        for (a, b) in e.images.iter().zip(&orig.images) {
            let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
            assert_eq!(a.path.file_name(), b.path.file_name());
            assert_eq!(std::fs::read(&a.path).unwrap(), std::fs::read(&b.path).unwrap());
        }
    }
    // A plain Udacity log: no header, relative paths.
    let log = std::fs::read_to_string(out.join("driving_log.csv")).unwrap();
    assert!(log.starts_with("IMG/center_"));
    let err = export(&s, &out).unwrap_err();
    assert!(matches!(err, RecordingError::Exists { .. }), "{err}");
}

#[test]
fn bad_edits_and_bad_journals_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    write_session(dir.path(), 10);
    let mut s = Session::open(dir.path()).unwrap();
    let err = s.edit(Edit::Delete { range: r(5, 11) }).unwrap_err().to_string();
    assert!(err.contains("ends past the last frame (10)"), "{err}");
    let err = s.edit(Edit::Delete { range: r(5, 5) }).unwrap_err().to_string();
    assert!(err.contains("empty"), "{err}");
    let err = s
        .edit(Edit::Scale { range: r(0, 5), labels: Labels::Steering, factor: f64::NAN })
        .unwrap_err()
        .to_string();
    assert!(err.contains("factor"), "{err}");
    assert_eq!(s.journal.revision(), 0, "rejected edits are not journalled");

    // A torn last line (a crash while appending) is dropped, then cut by the next append.
    s.edit(Edit::Delete { range: r(0, 2) }).unwrap();
    let journal = dir.path().join("edits.jsonl");
    let mut text = std::fs::read_to_string(&journal).unwrap();
    text.push_str("{\"rev\":2,\"at\":\"2026");
    std::fs::write(&journal, &text).unwrap();
    let mut s = Session::open(dir.path()).unwrap();
    assert!(
        s.warnings.iter().any(|w| w.contains("edits.jsonl line 2: incomplete")),
        "{:?}",
        s.warnings
    );
    s.edit(Edit::Delete { range: r(4, 6) }).unwrap();
    let s = Session::open(dir.path()).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(s.effective().kept().count(), 6);

    // A damaged line is skipped with a warning naming it; the session opens with the rest.
    let text = std::fs::read_to_string(&journal).unwrap().replacen("delete", "obliterate", 1);
    std::fs::write(&journal, text).unwrap();
    let s = Session::open(dir.path()).unwrap();
    assert!(
        s.warnings.iter().any(|w| w.starts_with("edits.jsonl line 1: skipped")),
        "{:?}",
        s.warnings
    );
    assert_eq!(s.effective().kept().count(), 8, "the edit on line 2 still applies");
}

/// Hand-edited journal lines with bad values, one per edit kind: each is skipped with a
/// warning naming its line, nothing panics, and the good lines around them apply.
#[test]
fn a_journal_read_checks_every_line_as_a_written_one_is_checked() {
    let dir = tempfile::tempdir().unwrap();
    write_session(dir.path(), 100);
    let at = "\"at\":\"2026-12-13T10:00:00.000Z\"";
    let bad = [
        r#"{"op":"delete","range":{"start":50,"end":10}}"#,
        r#"{"op":"restore","range":{"start":90,"end":120}}"#,
        r#"{"op":"set","range":{"start":0,"end":5},"labels":"sideways","value":0.1}"#,
        r#"{"op":"smooth","range":{"start":0,"end":5},"labels":"steering","smoothing":{"kind":"moving_average","window":1000000000000}}"#,
        r#"{"op":"smooth","range":{"start":0,"end":5},"labels":"steering","smoothing":{"kind":"gaussian","sigma":1e300}}"#,
        r#"{"op":"shift","range":{"start":0,"end":5},"labels":"steering","frames":-9223372036854775808}"#,
        r#"{"op":"tag","range":{"start":0,"end":5},"tag":"  "}"#,
        r#"{"op":"overdub","range":{"start":0,"end":5},"steering":[0.1,0.2]}"#,
    ];
    let mut lines: Vec<String> = bad
        .iter()
        .enumerate()
        .map(|(i, edit)| format!("{{\"rev\":{},{at},\"edit\":{edit}}}", i + 1))
        .collect();
    // A good edit, an undo of a skipped line, and a line that is not JSON at all.
    lines.push(format!(
        "{{\"rev\":9,{at},\"edit\":{{\"op\":\"delete\",\"range\":{{\"start\":0,\"end\":3}}}}}}"
    ));
    lines.push(format!("{{\"rev\":10,{at},\"undo\":2}}"));
    lines.push("not json".into());
    std::fs::write(dir.path().join("edits.jsonl"), lines.join("\n") + "\n").unwrap();
    let mut s = Session::open(dir.path()).unwrap();
    for line in (1..=8).chain([10, 11]) {
        let prefix = format!("edits.jsonl line {line}: skipped");
        assert!(s.warnings.iter().any(|w| w.starts_with(&prefix)), "line {line}: {:?}", s.warnings);
    }
    assert_eq!(s.warnings.len(), 10, "{:?}", s.warnings);
    assert_eq!(s.effective().kept().count(), 97, "only the good delete applies");
    // A new edit takes a revision above every line in the file, skipped ones included.
    let rev = s.edit(Edit::Delete { range: r(10, 12) }).unwrap();
    assert_eq!(rev, 11);
    let s = Session::open(dir.path()).unwrap();
    assert_eq!(s.effective().kept().count(), 95);
}
