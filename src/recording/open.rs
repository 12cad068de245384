//! Opening a session folder, whatever wrote it: a donkeycar tub ([`super::tub`]) becomes a
//! session here, one frame per readable record; any other folder is read as a pitwall or
//! Udacity session ([`Session::open_folder`]).

use std::collections::HashSet;
use std::ffi::OsString;
use std::path::{Path, PathBuf};

use super::DRIVING_LOG;
use super::RecordingError;
use super::journal::Journal;
use super::reader::{FrameEntry, ImageRef, Session, TimeSource};
use super::schema::{ControlMode, FrameRecord};
use super::tub::{self, DeletionRecord, IMAGES, TubLink};

impl Session {
    /// Reads the index of the session in `dir`: a pitwall session, a Udacity recording, or a
    /// donkeycar tub.
    pub fn open(dir: impl AsRef<Path>) -> Result<Self, RecordingError> {
        let dir = dir.as_ref();
        if !dir.join(DRIVING_LOG).is_file() && tub::is_tub(dir) {
            return open_tub(dir.to_owned());
        }
        Self::open_folder(dir)
    }
}

/// donkeycar's default drive loop rate, for tubs whose records carry no timestamps.
const DONKEY_LOOP_HZ: f64 = 20.0;

/// The tub in `dir` as a session: one frame per readable record, the center camera its
/// `cam/image_array`, the labels the driver's (`user/angle`, `user/throttle`), the model's
/// prediction the pilot's, who drove from `user/mode`, times from `_timestamp_ms`.
fn open_tub(dir: PathBuf) -> Result<Session, RecordingError> {
    let mut warnings = Vec::new();
    let tub = tub::read(&dir, &mut warnings)?;
    let images = dir.join(IMAGES);
    let listing: HashSet<OsString> = std::fs::read_dir(&images)
        .map(|entries| entries.filter_map(Result::ok).map(|e| e.file_name()).collect())
        .unwrap_or_default();
    let first_ms = tub.records.iter().find_map(|r| r.timestamp_ms);
    let stamped = tub.records.iter().all(|r| r.timestamp_ms.is_some());
    let mut frames = Vec::with_capacity(tub.records.len());
    let mut indexes = Vec::with_capacity(tub.records.len());
    for (i, r) in tub.records.iter().enumerate() {
        let t = match (stamped, r.timestamp_ms, first_ms) {
            (true, Some(ms), Some(first)) => (ms - first) as f64 / 1000.0,
            _ => i as f64 / DONKEY_LOOP_HZ,
        };
        let image = r.image.as_ref().map(|name| ImageRef {
            path: images.join(name),
            present: listing.contains(std::ffi::OsStr::new(name)),
        });
        let steering = r.user_angle.unwrap_or(0.0);
        let throttle = r.user_throttle.unwrap_or(0.0);
        let control = match r.user_mode.as_deref() {
            Some("local" | "local_angle") => ControlMode::Autonomous,
            _ => ControlMode::Manual,
        };
        frames.push(FrameEntry {
            line: r.index as usize + 1,
            t,
            images: [image.filter(|i| i.present), None, None],
            steering,
            throttle,
            brake: 0.0,
            speed_mph: 0.0,
            record: Some(FrameRecord {
                frame: r.index,
                t,
                control,
                expert_steering: r.user_angle,
                expert_throttle: r.user_throttle,
                model_steering: r.pilot_angle,
                model_throttle: r.pilot_throttle,
                steering,
                throttle,
                ..FrameRecord::default()
            }),
        });
        indexes.push(r.index);
    }
    let missing = frames.iter().filter(|f| f.images[0].is_none()).count();
    if missing > 0 {
        warnings.push(format!(
            "{missing} of {} records have no image under {IMAGES}/; they are kept out of training",
            frames.len()
        ));
    }
    let journal = Journal::load_for(&dir, Some(frames.len()), &mut warnings)?;
    Ok(Session {
        dir,
        info: None,
        frames,
        times: if stamped {
            TimeSource::RecordStamps
        } else {
            TimeSource::Assumed { rate_hz: DONKEY_LOOP_HZ }
        },
        journal,
        lock: None,
        warnings,
        tub: Some(TubLink {
            before: DeletionRecord::from_metadata(&tub.manifest.metadata)
                .map_or_else(|| tub.manifest.deleted.clone(), |r| r.others(&tub.manifest.deleted)),
            manifest: tub.manifest,
            indexes,
        }),
    })
}
