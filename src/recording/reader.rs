//! Opening a session folder: pitwall sessions, and every `driving_log.csv` + `IMG/` layout the
//! Udacity-era tools produced (see [`super::udacity_log`]). Opening reads the index only; no
//! image is decoded, and existence is checked against one listing of `IMG/`, so a 50,000-frame
//! session opens in a fraction of a second.
//!
//! Problems with user data are warnings with file and line, never a failure of the whole
//! session: a torn last line (an interrupted writer) is dropped, an unreadable row is skipped,
//! rows whose images are missing are kept and flagged, so they stay out of training.

use std::collections::HashSet;
use std::ffi::OsString;
use std::path::{Path, PathBuf};

use super::clock::Civil;
use super::journal::Journal;
use super::schema::{FrameRecord, SessionInfo};
use super::udacity_log::{is_header, parse_line};
use super::{DRIVING_LOG, FRAMES, IMG, LOCK, RecordingError, SESSION, basename};
use crate::sim::camera::CameraId;

/// Frame rate assumed when neither a sidecar nor the image names give times.
pub(crate) const ASSUMED_RATE_HZ: f64 = 10.0;

/// An image a row refers to.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageRef {
    /// Where the image is (or would be).
    pub path: PathBuf,
    /// Whether the file exists.
    pub present: bool,
}

/// One frame of the index.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameEntry {
    /// 1-based line of `driving_log.csv`, for messages.
    pub line: usize,
    /// Seconds since the first frame (see [`Session::times`]).
    pub t: f64,
    /// Center, left and right images, when the row names them.
    pub images: [Option<ImageRef>; 3],
    /// Steering label, -1..1.
    pub steering: f64,
    /// Throttle label.
    pub throttle: f64,
    /// Brake.
    pub brake: f64,
    /// Speed, mph.
    pub speed_mph: f64,
    /// The sidecar row, for pitwall sessions.
    pub record: Option<FrameRecord>,
}

impl FrameEntry {
    /// The image of one camera, when the row names it.
    pub fn image(&self, camera: CameraId) -> Option<&ImageRef> {
        self.images[camera_slot(camera)].as_ref()
    }

    /// True when the center image exists and so does every other image the row names.
    pub fn complete(&self) -> bool {
        self.images[0].as_ref().is_some_and(|i| i.present)
            && self.images.iter().flatten().all(|i| i.present)
    }
}

/// Index of a camera in [`FrameEntry::images`].
pub fn camera_slot(camera: CameraId) -> usize {
    match camera {
        CameraId::Center => 0,
        CameraId::Left => 1,
        CameraId::Right => 2,
    }
}

/// Where frame times came from.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeSource {
    /// The `frames.csv` sidecar.
    Sidecar,
    /// The timestamps in the image names (the Unity sim records at an irregular 8-13 Hz).
    FileNames,
    /// A donkeycar tub's `_timestamp_ms`, record by record.
    RecordStamps,
    /// Neither was available: frames are assumed evenly spaced at this rate.
    Assumed {
        /// Frames per second.
        rate_hz: f64,
    },
}

/// The writer's marker in a session folder.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WriterLock {
    /// Process id of the writer.
    pub pid: u32,
    /// When it started writing.
    pub started_at: String,
}

impl WriterLock {
    /// Whether the writer process still runs: `None` where the platform cannot tell.
    pub fn writer_alive(&self) -> Option<bool> {
        if self.pid == std::process::id() {
            return Some(true);
        }
        let proc = Path::new("/proc");
        proc.is_dir().then(|| proc.join(self.pid.to_string()).exists())
    }
}

/// An opened session: its metadata, the frame index, its edit journal and what was wrong.
#[derive(Debug, Clone)]
pub struct Session {
    /// The folder.
    pub dir: PathBuf,
    /// `session.toml`; `None` for plain Udacity folders.
    pub info: Option<SessionInfo>,
    /// Every readable frame, in recording order.
    pub frames: Vec<FrameEntry>,
    /// Where the times in [`FrameEntry::t`] came from.
    pub times: TimeSource,
    /// The edit journal (empty when there is none).
    pub journal: Journal,
    /// Present while a writer has the session open, or when one was killed with it open.
    pub lock: Option<WriterLock>,
    /// Problems found while reading, each naming its file and line.
    pub warnings: Vec<String>,
    /// Set when the folder is a donkeycar tub.
    pub tub: Option<super::tub::TubLink>,
}

impl Session {
    /// Reads the index of the pitwall or Udacity session in `dir` ([`Session::open`] takes
    /// donkeycar tubs too).
    pub fn open_folder(dir: impl AsRef<Path>) -> Result<Self, RecordingError> {
        let dir = dir.as_ref().to_owned();
        let log_path = dir.join(DRIVING_LOG);
        if !log_path.is_file() {
            return Err(if dir.is_dir() {
                RecordingError::NotASession { path: dir }
            } else {
                RecordingError::NoSuchFolder { path: dir }
            });
        }
        let info = read_toml::<SessionInfo>(&dir.join(SESSION))?;
        let lock = read_toml::<WriterLock>(&dir.join(LOCK))?;
        let mut warnings = Vec::new();
        let text = read_text(&log_path)?;
        let text = complete_lines(&text, info.is_some(), DRIVING_LOG, &mut warnings);
        let listing = list_images(&dir.join(IMG));
        let mut frames = Vec::new();
        let mut rows = 0usize; // data rows, including unreadable ones: the sidecar's numbering
        let mut first = true;
        let mut row_of_frame = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.strip_suffix('\r').unwrap_or(line);
            if line.trim().is_empty() {
                continue;
            }
            if std::mem::take(&mut first) && is_header(line) {
                continue;
            }
            rows += 1;
            match parse_line(line) {
                Ok(row) => {
                    let images = row.paths.map(|p| resolve_image(&dir, &listing, &p));
                    row_of_frame.push(rows - 1);
                    frames.push(FrameEntry {
                        line: i + 1,
                        t: 0.0,
                        images,
                        steering: row.steering,
                        throttle: row.throttle,
                        brake: row.brake,
                        speed_mph: row.speed,
                        record: None,
                    });
                }
                Err(e) => warnings.push(format!("{DRIVING_LOG} line {}: {e}; row skipped", i + 1)),
            }
        }
        let sidecar = read_sidecar(&dir.join(FRAMES), &mut warnings)?;
        attach_sidecar(&mut frames, &row_of_frame, sidecar, &mut warnings);
        let times = assign_times(&mut frames, info.as_ref());
        let missing = frames.iter().filter(|f| !f.complete()).collect::<Vec<_>>();
        if let Some(first) = missing.first() {
            warnings.push(format!(
                "{} of {} rows have missing images (first: {DRIVING_LOG} line {}); they are kept \
                 out of training",
                missing.len(),
                frames.len(),
                first.line
            ));
        }
        let journal = Journal::load_for(&dir, Some(frames.len()), &mut warnings)?;
        Ok(Self { dir, info, frames, times, journal, lock, warnings, tub: None })
    }

    /// Number of frames in the index.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True when the session has no frames.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
}

fn read_text(path: &Path) -> Result<String, RecordingError> {
    let bytes = std::fs::read(path).map_err(RecordingError::io(path))?;
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&bytes);
    // Old logs may carry paths in a legacy code page; keep the row rather than fail on it.
    Ok(String::from_utf8_lossy(bytes).into_owned())
}

fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<Option<T>, RecordingError> {
    match std::fs::read_to_string(path) {
        Ok(text) => toml::from_str(&text).map(Some).map_err(|e| RecordingError::Invalid {
            path: path.to_owned(),
            message: e.to_string().trim_end().to_owned(),
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(source) => Err(RecordingError::Io { path: path.to_owned(), source }),
    }
}

/// Drops a last line without its line end when it is the torn write of an interrupted
/// recorder. Foreign logs sometimes just lack the final newline, so there a last line is kept
/// (it is still dropped later if it does not parse).
fn complete_lines<'a>(
    text: &'a str,
    pitwall_session: bool,
    file: &str,
    warnings: &mut Vec<String>,
) -> &'a str {
    if text.is_empty() || text.ends_with('\n') || !pitwall_session {
        return text;
    }
    let keep = text.rfind('\n').map_or(0, |i| i + 1);
    let line = text[..keep].lines().count() + 1;
    warnings.push(format!(
        "{file} line {line}: incomplete last line dropped (the recording was interrupted)"
    ));
    &text[..keep]
}

fn list_images(img: &Path) -> HashSet<OsString> {
    std::fs::read_dir(img)
        .map(|entries| entries.filter_map(Result::ok).map(|e| e.file_name()).collect())
        .unwrap_or_default()
}

fn resolve_image(dir: &Path, listing: &HashSet<OsString>, path: &str) -> Option<ImageRef> {
    if path.is_empty() {
        return None;
    }
    let name = basename(path);
    if listing.contains(std::ffi::OsStr::new(name)) {
        return Some(ImageRef { path: dir.join(IMG).join(name), present: true });
    }
    let literal = Path::new(path);
    let literal = if literal.is_absolute() { literal.to_owned() } else { dir.join(literal) };
    let present = literal.is_file();
    Some(ImageRef { path: if present { literal } else { dir.join(IMG).join(name) }, present })
}

fn read_sidecar(
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<Vec<FrameRecord>, RecordingError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(source) => return Err(RecordingError::Io { path: path.to_owned(), source }),
    };
    let text = complete_lines(&text, true, FRAMES, warnings);
    let mut reader = csv::ReaderBuilder::new().has_headers(true).from_reader(text.as_bytes());
    let mut out = Vec::new();
    for (i, row) in reader.deserialize::<FrameRecord>().enumerate() {
        match row {
            Ok(r) => out.push(r),
            Err(e) => {
                warnings.push(format!(
                    "{FRAMES} line {}: {e}; the sidecar is ignored from here on",
                    i + 2
                ));
                break;
            }
        }
    }
    Ok(out)
}

/// Pairs sidecar rows with log rows by frame number. A sidecar row without its log row is the
/// frame a crash interrupted; a log row without a sidecar row keeps its Udacity fields only.
fn attach_sidecar(
    frames: &mut [FrameEntry],
    row_of_frame: &[usize],
    sidecar: Vec<FrameRecord>,
    warnings: &mut Vec<String>,
) {
    if sidecar.is_empty() {
        return;
    }
    let sidecar_rows = sidecar.len();
    let mut by_row: Vec<Option<FrameRecord>> = vec![None; sidecar_rows];
    for r in sidecar {
        if let Some(slot) = usize::try_from(r.frame).ok().and_then(|i| by_row.get_mut(i)) {
            *slot = Some(r);
        }
    }
    let mut unmatched = 0;
    for (frame, &row) in frames.iter_mut().zip(row_of_frame) {
        frame.record = by_row.get_mut(row).and_then(Option::take);
        unmatched += usize::from(frame.record.is_none());
    }
    if unmatched > 0 {
        warnings.push(format!("{unmatched} rows of {DRIVING_LOG} have no {FRAMES} row"));
    }
}

fn assign_times(frames: &mut [FrameEntry], info: Option<&SessionInfo>) -> TimeSource {
    if !frames.is_empty() && frames.iter().all(|f| f.record.is_some()) {
        for f in frames.iter_mut() {
            f.t = f.record.as_ref().map_or(0.0, |r| r.t);
        }
        return TimeSource::Sidecar;
    }
    let stamps: Option<Vec<i64>> = frames
        .iter()
        .map(|f| {
            let image = f.images.iter().flatten().next()?;
            let name = image.path.file_name()?.to_str()?;
            let stamp = name.split_once('_')?.1.rsplit_once('.')?.0;
            Civil::parse_stamp(stamp).map(Civil::unix_ms)
        })
        .collect();
    if let Some(stamps) = stamps
        && let Some(&first) = stamps.first()
    {
        for (f, ms) in frames.iter_mut().zip(stamps) {
            f.t = (ms - first) as f64 / 1000.0;
        }
        return TimeSource::FileNames;
    }
    let rate_hz = info.and_then(|i| i.frame_rate_hz).unwrap_or(ASSUMED_RATE_HZ).max(1e-3);
    for (i, f) in frames.iter_mut().enumerate() {
        f.t = i as f64 / rate_hz;
    }
    TimeSource::Assumed { rate_hz }
}
