//! donkeycar tubs (its datastore v2, donkeycar 4.x and 5.x) read as sessions, so `info`,
//! `review`, `train` and `export` take a tub folder as they take a pitwall or Udacity one.
//!
//! A tub is `manifest.json` (five JSON lines: the record keys, their types, user metadata,
//! manifest metadata, and the catalog list with `current_index`, `max_len` and
//! `deleted_indexes`), `catalog_N.catalog` files of one JSON record per line (each with a
//! `catalog_N.catalog_manifest` holding its line lengths), and `images/N_cam_image_array_.jpg`.
//! Records are read as donkeycar's own `Tub` iterates them: the catalogs in the manifest's
//! order, line by line, a record's tub index counting every line (an unreadable one too, which
//! is skipped with a warning), and `deleted_indexes` naming those indexes. The tub's files are
//! only read here, never rewritten; [`super::open`] makes a session of them.

use std::collections::BTreeSet;
use std::path::Path;

use serde_json::{Map, Value};

use super::RecordingError;

/// The tub's index file.
pub const MANIFEST: &str = "manifest.json";
/// The tub's image folder.
pub const IMAGES: &str = "images";

/// The record keys pitwall reads (every other key is kept in [`TubRecord::extra`]).
const KEYS: [&str; 9] = [
    "cam/image_array",
    "user/angle",
    "user/throttle",
    "user/mode",
    "pilot/angle",
    "pilot/throttle",
    "_timestamp_ms",
    "_index",
    "_session_id",
];

/// What `manifest.json` says.
#[derive(Debug, Clone, PartialEq)]
pub struct TubManifest {
    /// The record keys, as donkeycar's `TubWriter` was given them.
    pub inputs: Vec<String>,
    /// Their types (`image_array`, `float`, `str`...).
    pub types: Vec<String>,
    /// The catalog files, in order.
    pub catalogs: Vec<String>,
    /// The index the next record would get: the number of records ever written.
    pub current_index: u64,
    /// Records per catalog.
    pub max_len: u64,
    /// Tub indexes marked deleted (by donkeycar, or by pitwall's review).
    pub deleted: BTreeSet<u64>,
    /// The manifest metadata (line 4), where pitwall keeps what it deleted.
    pub metadata: Value,
}

/// One record of a catalog.
#[derive(Debug, Clone, PartialEq)]
pub struct TubRecord {
    /// The record's tub index: its line's position across the catalogs.
    pub index: u64,
    /// The camera image's file name under `images/`.
    pub image: Option<String>,
    /// The driver's steering, -1..1.
    pub user_angle: Option<f64>,
    /// The driver's throttle.
    pub user_throttle: Option<f64>,
    /// Who drove: `user`, `local_angle` (the pilot steers) or `local` (the pilot drives).
    pub user_mode: Option<String>,
    /// The pilot's steering, when a pilot ran.
    pub pilot_angle: Option<f64>,
    /// The pilot's throttle.
    pub pilot_throttle: Option<f64>,
    /// When the record was written, ms since the Unix epoch.
    pub timestamp_ms: Option<i64>,
    /// The drive session that wrote it (`YY-MM-DD_N`).
    pub session_id: Option<String>,
    /// Every other key, as written.
    pub extra: Map<String, Value>,
}

/// A tub's manifest and its readable records, in the order donkeycar iterates them.
#[derive(Debug, Clone, PartialEq)]
pub struct Tub {
    /// The manifest.
    pub manifest: TubManifest,
    /// The records, deleted ones included.
    pub records: Vec<TubRecord>,
}

/// Whether `dir` holds a tub.
pub fn is_tub(dir: &Path) -> bool {
    dir.join(MANIFEST).is_file()
}

/// The records ever written to the tub in `dir`, from its manifest alone (for listings).
pub fn records_written(dir: &Path) -> Option<usize> {
    let text = std::fs::read_to_string(dir.join(MANIFEST)).ok()?;
    usize::try_from(parse_manifest(&text).ok()?.current_index).ok()
}

/// Reads the tub in `dir`; problems that leave the rest readable (a torn or unreadable record,
/// a catalog missing from the disk) go to `warnings`, each naming its file and line.
pub fn read(dir: &Path, warnings: &mut Vec<String>) -> Result<Tub, RecordingError> {
    let path = dir.join(MANIFEST);
    let text = std::fs::read_to_string(&path).map_err(RecordingError::io(&path))?;
    let manifest = parse_manifest(&text)
        .map_err(|message| RecordingError::Invalid { path: path.clone(), message })?;
    let mut records = Vec::new();
    let mut index = 0u64;
    for catalog in &manifest.catalogs {
        let file = dir.join(catalog);
        if catalog.contains(['/', '\\']) || catalog.contains("..") {
            warnings.push(format!("{MANIFEST}: catalog `{catalog}` is not a file name; skipped"));
            continue;
        }
        let text = match std::fs::read(&file) {
            Ok(bytes) => String::from_utf8_lossy(&bytes).into_owned(),
            Err(e) => {
                warnings.push(format!("{catalog}: {e}; its records are missing"));
                continue;
            }
        };
        for (line, content) in text.lines().enumerate() {
            let content = content.trim_end_matches('\r');
            if content.is_empty() {
                continue;
            }
            match parse_record(content, index) {
                Ok(record) => records.push(record),
                Err(e) => {
                    warnings.push(format!("{catalog} line {}: {e}; record skipped", line + 1));
                }
            }
            index += 1;
        }
    }
    Ok(Tub { manifest, records })
}

fn parse_manifest(text: &str) -> Result<TubManifest, String> {
    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
    let mut next = |what: &str, number: usize| -> Result<Value, String> {
        let line = lines.next().ok_or_else(|| format!("line {number} ({what}) is missing"))?;
        serde_json::from_str(line).map_err(|e| format!("line {number} ({what}): {e}"))
    };
    let strings = |value: Value, what: &str| -> Result<Vec<String>, String> {
        serde_json::from_value(value).map_err(|e| format!("{what}: {e}"))
    };
    let inputs = strings(next("the record keys", 1)?, "line 1 (the record keys)")?;
    let types = strings(next("their types", 2)?, "line 2 (the types)")?;
    next("the user metadata", 3)?;
    let metadata = next("the manifest metadata", 4)?;
    let catalog = next("the catalog metadata", 5)?;
    let field = |name: &str| {
        catalog.get(name).ok_or_else(|| format!("line 5 (the catalog metadata) lacks `{name}`"))
    };
    let catalogs = strings(field("paths")?.clone(), "line 5: `paths`")?;
    let count = |name: &str| -> Result<u64, String> {
        field(name)?.as_u64().ok_or_else(|| format!("line 5: `{name}` is not a count"))
    };
    let deleted = field("deleted_indexes")?
        .as_array()
        .ok_or("line 5: `deleted_indexes` is not a list")?
        .iter()
        .map(|v| v.as_u64().ok_or_else(|| format!("line 5: deleted index {v} is not an index")))
        .collect::<Result<BTreeSet<u64>, String>>()?;
    Ok(TubManifest {
        inputs,
        types,
        catalogs,
        current_index: count("current_index")?,
        max_len: count("max_len")?,
        deleted,
        metadata,
    })
}

fn parse_record(line: &str, index: u64) -> Result<TubRecord, String> {
    let Value::Object(mut map) = serde_json::from_str::<Value>(line).map_err(|e| e.to_string())?
    else {
        return Err("not a JSON object".into());
    };
    let number = |map: &Map<String, Value>, key: &str| -> Result<Option<f64>, String> {
        match map.get(key) {
            None | Some(Value::Null) => Ok(None),
            Some(v) => v
                .as_f64()
                .filter(|x| x.is_finite())
                .map(Some)
                .ok_or_else(|| format!("`{key}` is {v}, not a number")),
        }
    };
    let text = |map: &Map<String, Value>, key: &str| {
        map.get(key).and_then(Value::as_str).map(str::to_owned)
    };
    let image = text(&map, "cam/image_array");
    if let Some(name) = &image
        && (name.contains(['/', '\\']) || name.contains(".."))
    {
        return Err(format!("image `{name}` is not a file name"));
    }
    let record = TubRecord {
        index,
        image,
        user_angle: number(&map, "user/angle")?,
        user_throttle: number(&map, "user/throttle")?,
        user_mode: text(&map, "user/mode"),
        pilot_angle: number(&map, "pilot/angle")?,
        pilot_throttle: number(&map, "pilot/throttle")?,
        timestamp_ms: map.get("_timestamp_ms").and_then(Value::as_i64),
        session_id: text(&map, "_session_id"),
        extra: Map::new(),
    };
    for key in KEYS {
        map.remove(key);
    }
    Ok(TubRecord { extra: map, ..record })
}

/// What a session read from a tub keeps of it: the manifest, and each frame's tub index (the
/// frames are the readable records, in order).
#[derive(Debug, Clone, PartialEq)]
pub struct TubLink {
    /// The manifest as read.
    pub manifest: TubManifest,
    /// The tub index of each frame.
    pub indexes: Vec<u64>,
    /// The deletions that are not the journal's (donkeycar's own): the view starts from them.
    pub before: BTreeSet<u64>,
}

impl TubLink {
    /// Whether frame `frame` was deleted outside pitwall's journal.
    pub fn deleted(&self, frame: usize) -> bool {
        self.indexes.get(frame).is_some_and(|i| self.before.contains(i))
    }
}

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
