//! Keeping a session folder resumable: the writer's lock file, cutting a torn tail left by a
//! killed writer back to the frames that `driving_log.csv` and `frames.csv` both hold whole,
//! and removing the images of the frame it was writing.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use super::reader::{FrameEntry, WriterLock};
use super::schema::frames_header;
use super::{DRIVING_LOG, FRAMES, IMG, LOCK, RecordingError, clock, write_atomic};

/// Writes the lock that marks the session as being written by this process.
pub(super) fn write_lock(dir: &Path) -> Result<(), RecordingError> {
    let lock = WriterLock { pid: std::process::id(), started_at: clock::now_rfc3339() };
    let text = toml::to_string(&lock).unwrap_or_default();
    write_atomic(&dir.join(LOCK), text.as_bytes())
}

/// Truncates `driving_log.csv` and `frames.csv` to the frames both hold whole; returns how many.
pub(super) fn cut_to_whole_frames(dir: &Path) -> Result<usize, RecordingError> {
    let log_path = dir.join(DRIVING_LOG);
    let side_path = dir.join(FRAMES);
    let log = std::fs::read(&log_path).map_err(RecordingError::io(&log_path))?;
    let side = std::fs::read(&side_path).map_err(RecordingError::io(&side_path))?;
    let log_ends: Vec<usize> = newline_ends(&log);
    // The sidecar's first line is its header.
    let side_ends: Vec<usize> = newline_ends(&side);
    let rows = log_ends.len().min(side_ends.len().saturating_sub(1));
    let cut = |path: &Path, len: usize| -> Result<(), RecordingError> {
        let f =
            std::fs::OpenOptions::new().write(true).open(path).map_err(RecordingError::io(path))?;
        f.set_len(len as u64).and_then(|()| f.sync_all()).map_err(RecordingError::io(path))
    };
    cut(&log_path, if rows == 0 { 0 } else { log_ends[rows - 1] })?;
    if side_ends.is_empty() {
        write_atomic(&side_path, frames_header().as_bytes())?;
    } else {
        cut(&side_path, side_ends[rows])?;
    }
    Ok(rows)
}

/// Brings a sidecar written by an older pitwall up to this one's columns before rows are
/// appended to it: the new header, and each old row with the new trailing columns empty (their
/// `None`). Atomic; a sidecar with columns this version does not know is left alone.
pub(super) fn upgrade_sidecar(dir: &Path) -> Result<(), RecordingError> {
    let path = dir.join(FRAMES);
    let text = std::fs::read_to_string(&path).map_err(RecordingError::io(&path))?;
    let header = frames_header();
    let Some((old_header, rows)) = text.split_once('\n') else { return Ok(()) };
    let new_header = header.trim_end();
    let Some(added) = new_header.strip_prefix(old_header).filter(|a| a.starts_with(',')) else {
        return Ok(());
    };
    let padding = ",".repeat(added.matches(',').count());
    let mut upgraded = header.clone();
    for row in rows.lines() {
        upgraded.push_str(row);
        upgraded.push_str(&padding);
        upgraded.push('\n');
    }
    write_atomic(&path, upgraded.as_bytes())
}

/// Byte offsets just past each `\n`.
fn newline_ends(bytes: &[u8]) -> Vec<usize> {
    bytes.iter().enumerate().filter(|(_, b)| **b == b'\n').map(|(i, _)| i + 1).collect()
}

/// Removes the images a killed writer wrote for a frame whose rows it never wrote: files in
/// `IMG/` that no kept frame names and whose time stamp is after the last kept frame's. The
/// writer writes a frame's images before its rows, so a kill in between leaves them, and the
/// resumed writer would take the same names for its first frame. Returns how many were removed.
pub(super) fn remove_torn_images(dir: &Path, kept: &[FrameEntry]) -> Result<usize, RecordingError> {
    let img = dir.join(IMG);
    let Ok(entries) = std::fs::read_dir(&img) else { return Ok(0) };
    let referenced: HashSet<PathBuf> =
        kept.iter().flat_map(|f| f.images.iter().flatten().map(|i| i.path.clone())).collect();
    // Names are `{camera}_{stamp}.jpg` with a fixed-width stamp, so stamps sort as text.
    let stamp = |path: &Path| -> Option<String> {
        let name = path.file_name()?.to_str()?;
        Some(name.split_once('_')?.1.to_owned())
    };
    let last =
        kept.iter().rev().flat_map(|f| f.images.iter().flatten()).find_map(|i| stamp(&i.path));
    let mut removed = 0;
    for entry in entries.flatten() {
        let path = entry.path();
        let torn = !referenced.contains(&path)
            && stamp(&path).is_some_and(|s| last.as_ref().is_none_or(|last| s > *last));
        if torn {
            std::fs::remove_file(&path).map_err(RecordingError::io(&path))?;
            removed += 1;
        }
    }
    Ok(removed)
}
