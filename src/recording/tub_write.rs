//! Writing donkeycar tubs: the deletions made in pitwall, put where donkeycar reads them (the
//! manifest's `deleted_indexes`), and whole new tubs from any session's effective view
//! (`pitwall export --format tub`).
//!
//! A tub's catalogs and images are never rewritten. Its `manifest.json` is, atomically, with
//! its first three lines kept byte for byte and exactly five lines, as donkeycar's own
//! `Manifest` rewrites its last line in place. What was deleted before pitwall touched the tub
//! is kept under a `pitwall` key of the manifest metadata (line 4, which donkeycar carries
//! through its own rewrites), so undoing a delete in pitwall never restores a record that
//! donkeycar deleted, and a delete made in donkeycar in between is noticed, not overwritten.

use std::collections::BTreeSet;
use std::path::Path;

use serde_json::{Map, Value, json};

use super::export::ExportReport;
use super::journal::Journal;
use super::reader::Session;
use super::tub::{IMAGES, MANIFEST};
use super::view::EffectiveView;
use super::{RecordingError, write_atomic};

/// The manifest-metadata key under which pitwall keeps its record of the deletions.
pub const PITWALL_KEY: &str = "pitwall";

/// What pitwall last knew of a tub's deletions: those it found (`before`) and those it wrote.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DeletionRecord {
    /// Deleted by someone else, before or between pitwall's edits.
    pub before: BTreeSet<u64>,
    /// The `deleted_indexes` pitwall last wrote.
    pub written: BTreeSet<u64>,
}

impl DeletionRecord {
    /// Reads the record from the manifest metadata; `None` when pitwall never wrote one.
    pub fn from_metadata(metadata: &Value) -> Option<Self> {
        let record = metadata.get(PITWALL_KEY)?;
        let set = |key: &str| -> Option<BTreeSet<u64>> {
            record.get(key)?.as_array()?.iter().map(Value::as_u64).collect()
        };
        Some(Self { before: set("deleted_before")?, written: set("deleted_written")? })
    }

    /// The deletions that are not pitwall's, given the manifest's `deleted` now: those found
    /// before, plus any deleted since pitwall wrote, less any restored since.
    pub fn others(&self, deleted: &BTreeSet<u64>) -> BTreeSet<u64> {
        let added = deleted.difference(&self.written);
        let removed: BTreeSet<u64> = self.written.difference(deleted).copied().collect();
        self.before.iter().chain(added).filter(|i| !removed.contains(i)).copied().collect()
    }
}

/// Writes the deletions of `journal`'s view of `session` into its tub's manifest, when the
/// session is a tub; returns the number of deleted indexes written.
///
/// Refuses, naming the file, when the manifest's deletions changed since the tub was opened
/// and since pitwall last wrote them (donkeycar's tub manager, say): reopening the tub picks
/// the change up.
pub fn sync_deletions(
    session: &Session,
    journal: &Journal,
) -> Result<Option<usize>, RecordingError> {
    let Some(link) = &session.tub else { return Ok(None) };
    let path = session.dir.join(MANIFEST);
    let invalid = |message: String| RecordingError::Invalid { path: path.clone(), message };
    let text = std::fs::read_to_string(&path).map_err(RecordingError::io(&path))?;
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let [inputs, types, user, metadata, catalog] = lines[..] else {
        return Err(invalid(format!("has {} lines, not donkeycar's 5", lines.len())));
    };
    let parse = |line: &str, what: &str| -> Result<Map<String, Value>, RecordingError> {
        match serde_json::from_str(line) {
            Ok(Value::Object(map)) => Ok(map),
            _ => Err(invalid(format!("its {what} line is not a JSON object"))),
        }
    };
    let mut metadata = parse(metadata, "manifest metadata")?;
    let mut catalog = parse(catalog, "catalog metadata")?;
    let on_disk: BTreeSet<u64> = catalog
        .get("deleted_indexes")
        .and_then(Value::as_array)
        .map(|list| list.iter().filter_map(Value::as_u64).collect())
        .unwrap_or_default();
    let ours = DeletionRecord::from_metadata(&Value::Object(metadata.clone()));
    if on_disk != link.manifest.deleted && ours.as_ref().is_none_or(|r| r.written != on_disk) {
        return Err(invalid(
            "its deleted_indexes changed since pitwall opened the tub (donkeycar's tub manager?); \
             reopen the tub to pick the change up"
                .into(),
        ));
    }
    let view = EffectiveView::with_journal(session, journal);
    let readable: BTreeSet<u64> = link.indexes.iter().copied().collect();
    // Unreadable records keep whatever deletion they had: pitwall cannot show them.
    let mut deleted: BTreeSet<u64> =
        link.before.iter().filter(|i| !readable.contains(i)).copied().collect();
    deleted.extend(view.frames.iter().filter(|f| f.deleted).map(|f| link.indexes[f.index]));
    metadata.insert(
        PITWALL_KEY.into(),
        json!({ "deleted_before": link.before, "deleted_written": deleted }),
    );
    catalog.insert("deleted_indexes".into(), json!(deleted));
    let rewritten = [
        inputs.to_owned(),
        types.to_owned(),
        user.to_owned(),
        python_json(&Value::Object(metadata)),
        python_json(&Value::Object(catalog)),
    ];
    let mut out = rewritten.join("\n");
    out.push('\n');
    write_atomic(&path, out.as_bytes())?;
    Ok(Some(deleted.len()))
}

/// JSON as Python's `json.dumps` writes it (`", "` and `": "` separators, non-ASCII escaped),
/// so that donkeycar's line lengths, counted in characters, are byte counts here too.
pub fn python_json(value: &Value) -> String {
    let mut out = String::new();
    write_python_json(value, &mut out);
    out
}

fn write_python_json(value: &Value, out: &mut String) {
    match value {
        Value::Array(items) => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                write_python_json(item, out);
            }
            out.push(']');
        }
        Value::Object(map) => {
            out.push('{');
            for (i, (key, item)) in map.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                write_python_string(key, out);
                out.push_str(": ");
                write_python_json(item, out);
            }
            out.push('}');
        }
        Value::String(s) => write_python_string(s, out),
        other => out.push_str(&other.to_string()),
    }
}

fn write_python_string(s: &str, out: &mut String) {
    let quoted = serde_json::to_string(s).unwrap_or_else(|_| "\"\"".into());
    for c in quoted.chars() {
        if c.is_ascii() {
            out.push(c);
        } else {
            let mut units = [0u16; 2];
            for unit in c.encode_utf16(&mut units) {
                out.push_str(&format!("\\u{unit:04x}"));
            }
        }
    }
}

/// Records per catalog file, donkeycar's default.
const CATALOG_LEN: usize = 1000;
/// donkeycar's default camera size, which `donkey train` expects.
pub const TUB_IMAGE_SIZE: (u32, u32) = (160, 120);

/// Writes the effective view of `session` as a new tub in `dir` (an empty folder): the center
/// camera at 160x120 (copied when it already is, otherwise resized), the effective labels as
/// `user/angle` and `user/throttle`, who drove as `user/mode`, the model's prediction, when the
/// session has one, as `pilot/angle` and `pilot/throttle`.
pub(super) fn write_tub(session: &Session, dir: &Path) -> Result<ExportReport, RecordingError> {
    let images = dir.join(IMAGES);
    std::fs::create_dir_all(&images).map_err(RecordingError::io(&images))?;
    let view = session.effective();
    let mut report = ExportReport {
        out: dir.to_owned(),
        frames: 0,
        deleted: 0,
        missing_images: 0,
        revision: view.revision,
    };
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
        let record = frame.record.as_ref();
        let mut line = Map::new();
        line.insert("cam/image_array".into(), json!(name));
        line.insert("user/angle".into(), json!(edited.steering));
        line.insert("user/throttle".into(), json!(edited.throttle));
        let autonomous =
            record.is_some_and(|r| r.control == super::schema::ControlMode::Autonomous);
        line.insert("user/mode".into(), json!(if autonomous { "local" } else { "user" }));
        if piloted {
            let model = record.and_then(|r| r.model_steering.zip(r.model_throttle));
            if let Some((angle, throttle)) = model {
                line.insert("pilot/angle".into(), json!(angle));
                line.insert("pilot/throttle".into(), json!(throttle));
            }
        }
        line.insert("_index".into(), json!(index));
        line.insert("_session_id".into(), json!(session_id));
        line.insert("_timestamp_ms".into(), json!(started_ms + (frame.t * 1000.0).round() as i64));
        if index % CATALOG_LEN == 0 {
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
    let exported_from = format!("{} at edit revision {}", session.dir.display(), view.revision);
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
            "current_index": report.frames,
            "max_len": CATALOG_LEN,
            "deleted_indexes": [],
        }),
    ];
    let text: String = manifest.iter().map(|line| python_json(line) + "\n").collect();
    write_atomic(&dir.join(MANIFEST), text.as_bytes())?;
    Ok(report)
}

/// donkeycar's session id, `YY-MM-DD_N`, for the day the session started.
fn tub_session_id(started_unix_ms: i64) -> String {
    let day = super::clock::Civil::from_unix_ms(started_unix_ms);
    format!("{:02}-{:02}-{:02}_0", day.year.rem_euclid(100), day.month, day.day)
}

/// Copies a 160x120 JPEG as is; decodes, resizes (stretching to 4:3) and re-encodes any other.
fn write_tub_image(from: &Path, to: &Path) -> Result<(), RecordingError> {
    let bytes = std::fs::read(from).map_err(RecordingError::io(from))?;
    let image = image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg)
        .map_err(|e| RecordingError::Invalid { path: from.to_owned(), message: e.to_string() })?
        .to_rgb8();
    let (w, h) = TUB_IMAGE_SIZE;
    // The folder is staged and renamed into place whole, so plain writes suffice.
    let written = if image.dimensions() == (w, h) {
        std::fs::write(to, &bytes)
    } else {
        let resized = image::imageops::resize(&image, w, h, image::imageops::FilterType::Triangle);
        std::fs::write(to, crate::sim::camera::encode_jpeg(resized.as_raw(), w, h))
    };
    written.map_err(RecordingError::io(to))
}
