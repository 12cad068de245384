//! `pitwall export --format tub` (and `record --format tub`): any session's effective view
//! written as a new donkeycar tub that `donkey train` reads as it is: the center camera as a
//! donkeycar camera's 160 x 120 frames, catalogs of 1,000 records with the line lengths donkeycar
//! seeks by, and records written as Python's `json.dumps` writes them.

use std::path::Path;

use serde_json::{Map, Value, json};

use super::reader::{FrameEntry, Session};
use super::schema::ControlMode;
use super::tub::{IMAGES, MANIFEST, PITWALL_KEY};
use super::tub_write::python_json;
use super::view::EffectiveFrame;
use super::{RecordingError, write_atomic};
use crate::sim::camera::donkey::donkey_jpeg;

/// What [`write_tub`] wrote.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(super) struct TubWritten {
    /// Records written.
    pub frames: usize,
    /// Frames left out because they are deleted.
    pub deleted: usize,
    /// Frames left out because the center image is missing.
    pub missing_images: usize,
    /// The journal revision written.
    pub revision: u64,
}

/// Records per catalog file, donkeycar's default.
const CATALOG_LEN: usize = 1000;

/// Writes the effective view of `session` as a new tub in `dir` (an empty folder): the center
/// camera at 160x120 (copied when it already is, otherwise resized: [`donkey_jpeg`]), the effective labels as
/// `user/angle` and `user/throttle`, who drove as `user/mode`, the model's prediction, when the
/// session has one, as `pilot/angle` and `pilot/throttle`.
pub(super) fn write_tub(session: &Session, dir: &Path) -> Result<TubWritten, RecordingError> {
    let images = dir.join(IMAGES);
    std::fs::create_dir_all(&images).map_err(RecordingError::io(&images))?;
    let view = session.effective();
    let mut report = TubWritten { revision: view.revision, ..TubWritten::default() };
    let started_ms = session.info.as_ref().map_or(0, |i| i.started_unix_ms);
    let session_id = tub_session_id(started_ms);
    let piloted = session
        .frames
        .iter()
        .any(|f| f.record.as_ref().is_some_and(|r| r.model_steering.is_some()));
    // Each catalog's name, text and line lengths.
    let mut catalogs: Vec<(String, String, Vec<usize>)> = Vec::new();
    for edited in &view.frames {
        let frame = &session.frames[edited.index];
        if edited.deleted {
            report.deleted += 1;
            continue;
        }
        let Some(center) = &frame.images[0] else {
            report.missing_images += 1;
            continue;
        };
        let index = report.frames;
        let name = format!("{index}_cam_image_array_.jpg");
        write_tub_image(&center.path, &images.join(&name))?;
        let mut line = record_line(frame, edited, piloted, &name);
        line.insert("_index".into(), json!(index));
        line.insert("_session_id".into(), json!(session_id));
        line.insert("_timestamp_ms".into(), json!(started_ms + (frame.t * 1000.0).round() as i64));
        if index.is_multiple_of(CATALOG_LEN) {
            let name = format!("catalog_{}.catalog", index / CATALOG_LEN);
            catalogs.push((name, String::new(), Vec::new()));
        }
        let line = python_json(&Value::Object(line)) + "\n";
        let (_, text, lengths) = catalogs.last_mut().expect("a catalog was opened at index 0");
        lengths.push(line.len());
        text.push_str(&line);
        report.frames += 1;
    }
    if catalogs.is_empty() {
        catalogs.push(("catalog_0.catalog".into(), String::new(), Vec::new()));
    }
    let created = started_ms as f64 / 1000.0;
    for (n, (file, text, lengths)) in catalogs.iter().enumerate() {
        write_atomic(&dir.join(file), text.as_bytes())?;
        let manifest = json!({
            "created_at": created,
            "line_lengths": lengths,
            "path": format!("catalog_{n}.catalog_manifest"),
            "start_index": n * CATALOG_LEN,
        });
        let name = file.replace(".catalog", ".catalog_manifest");
        write_atomic(&dir.join(name), (python_json(&manifest) + "\n").as_bytes())?;
    }
    write_manifest(
        dir,
        &catalogs,
        report.frames,
        piloted,
        &session_id,
        created,
        &exported_from(session, view.revision),
    )?;
    Ok(report)
}

/// One record's keys other than the private ones (`_index`, `_session_id`, `_timestamp_ms`).
fn record_line(
    frame: &FrameEntry,
    edited: &EffectiveFrame,
    piloted: bool,
    image: &str,
) -> Map<String, Value> {
    let record = frame.record.as_ref();
    let mut line = Map::new();
    line.insert("cam/image_array".into(), json!(image));
    line.insert("user/angle".into(), json!(edited.steering));
    line.insert("user/throttle".into(), json!(edited.throttle));
    let autonomous = record.is_some_and(|r| r.control == ControlMode::Autonomous);
    line.insert("user/mode".into(), json!(if autonomous { "local" } else { "user" }));
    if piloted
        && let Some((angle, throttle)) = record.and_then(|r| r.model_steering.zip(r.model_throttle))
    {
        line.insert("pilot/angle".into(), json!(angle));
        line.insert("pilot/throttle".into(), json!(throttle));
    }
    line
}

fn exported_from(session: &Session, revision: u64) -> String {
    format!("{} at edit revision {revision}", session.dir.display())
}

/// The tub's `manifest.json`: the keys and their types, the session, the catalogs.
fn write_manifest(
    dir: &Path,
    catalogs: &[(String, String, Vec<usize>)],
    records: usize,
    piloted: bool,
    session_id: &str,
    created: f64,
    exported_from: &str,
) -> Result<(), RecordingError> {
    let (inputs, types): (Vec<&str>, Vec<&str>) = [
        ("cam/image_array", "image_array"),
        ("user/angle", "float"),
        ("user/throttle", "float"),
        ("user/mode", "str"),
    ]
    .into_iter()
    .chain(
        piloted
            .then_some([("pilot/angle", "float"), ("pilot/throttle", "float")])
            .into_iter()
            .flatten(),
    )
    .unzip();
    let manifest = [
        json!(inputs),
        json!(types),
        json!({}),
        json!({
            "created_at": created,
            "sessions": { "all_full_ids": [session_id], "last_full_id": session_id, "last_id": 0 },
            PITWALL_KEY: { "exported_from": exported_from },
        }),
        json!({
            "paths": catalogs.iter().map(|(f, ..)| f.as_str()).collect::<Vec<_>>(),
            "current_index": records,
            "max_len": CATALOG_LEN,
            "deleted_indexes": [],
        }),
    ];
    let text: String = manifest.iter().map(|line| python_json(line) + "\n").collect();
    write_atomic(&dir.join(MANIFEST), text.as_bytes())
}

/// donkeycar's session id, `YY-MM-DD_N`, for the day the session started.
fn tub_session_id(started_unix_ms: i64) -> String {
    let day = super::clock::Civil::from_unix_ms(started_unix_ms);
    format!("{:02}-{:02}-{:02}_0", day.year.rem_euclid(100), day.month, day.day)
}

/// The center camera's JPEG as a donkeycar camera's ([`donkey_jpeg`]).
fn write_tub_image(from: &Path, to: &Path) -> Result<(), RecordingError> {
    let bytes = std::fs::read(from).map_err(RecordingError::io(from))?;
    let frame = donkey_jpeg(&bytes)
        .map_err(|e| RecordingError::Invalid { path: from.to_owned(), message: e.to_string() })?;
    // The folder is staged and renamed into place whole, so a plain write suffices.
    std::fs::write(to, frame).map_err(RecordingError::io(to))
}
