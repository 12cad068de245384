//! The deletions made in pitwall on a donkeycar tub, put where donkeycar reads them: the
//! manifest's `deleted_indexes`. (Whole new tubs are [`super::tub_export`]'s.)
//!
//! A tub's catalogs and images are never rewritten. Its `manifest.json` is, atomically, with
//! its first three lines kept byte for byte and exactly five lines, as donkeycar's own
//! `Manifest` rewrites its last line in place. What was deleted before pitwall touched the tub
//! is kept under a `pitwall` key of the manifest metadata (line 4, which donkeycar carries
//! through its own rewrites), so undoing a delete in pitwall never restores a record that
//! donkeycar deleted, and a delete made in donkeycar in between is noticed, not overwritten.

use std::collections::BTreeSet;
use std::fmt::Write as _;

use serde_json::{Map, Value, json};

use super::journal::Journal;
use super::reader::Session;
use super::tub::{DeletionRecord, MANIFEST, PITWALL_KEY};
use super::view::EffectiveView;
use super::{RecordingError, write_atomic};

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
                let _ = write!(out, "\\u{unit:04x}");
            }
        }
    }
}
