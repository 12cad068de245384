//! The workspace folder and its layout: one folder per recorded session directly under it
//! (named by its UTC start stamp, so name order is time order), trained models in `models/`,
//! and the history log [`HISTORY`](crate::eval::history::HISTORY).
//!
//! Listing the sessions reads a few kilobytes per session, never a whole log: a picker over a
//! workspace of hour-long recordings opens at once.

use std::io::{Read as _, Seek as _, SeekFrom};
use std::path::{Path, PathBuf};

use crate::recording::clock::{self, Civil};
use crate::recording::{DRIVING_LOG, EDITS, FRAMES, tub};

/// The folder trained models are written into.
pub const MODELS: &str = "models";

/// One session, as the pickers list it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SessionSummary {
    /// The folder.
    pub path: PathBuf,
    /// Its name.
    pub name: String,
    /// Frames recorded.
    pub frames: usize,
    /// Lines of its edit journal (its revision).
    pub revision: usize,
}

/// Sessions directly under `workspace`, newest name first; an unreadable folder lists nothing.
pub fn sessions(workspace: &Path) -> Vec<SessionSummary> {
    let Ok(entries) = std::fs::read_dir(workspace) else { return Vec::new() };
    let mut sessions: Vec<SessionSummary> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.join(DRIVING_LOG).is_file() || tub::is_tub(p))
        .map(|path| SessionSummary {
            name: path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
            frames: frames_of(&path),
            revision: count_lines(&path.join(EDITS)),
            path,
        })
        .collect();
    sessions.sort_by(|a, b| b.name.cmp(&a.name));
    sessions
}

/// A new model file's path: `models/model-<UTC stamp>.safetensors`.
pub fn new_model_path(workspace: &Path) -> PathBuf {
    let stamp = Civil::from_unix_ms(clock::now_unix_ms()).rfc3339().replace(':', "-");
    workspace.join(MODELS).join(format!("model-{stamp}.safetensors"))
}

/// The frames of a session: one more than the frame number on the last whole line of its
/// `frames.csv` (the recorder numbers frames from 0 without gaps), so only the file's tail is
/// read; a session without that sidecar (an imported Udacity log) has its log's lines counted,
/// and a donkeycar tub its manifest's record count.
fn frames_of(session: &Path) -> usize {
    if !session.join(DRIVING_LOG).is_file()
        && let Some(records) = tub::records_written(session)
    {
        return records;
    }
    last_frame_number(&session.join(FRAMES))
        .map_or_else(|| count_lines(&session.join(DRIVING_LOG)), |last| last + 1)
}

/// The first column of the last newline-terminated line, when it is a number (not the header).
fn last_frame_number(path: &Path) -> Option<usize> {
    const TAIL: u64 = 4096;
    let mut file = std::fs::File::open(path).ok()?;
    let len = file.metadata().ok()?.len();
    file.seek(SeekFrom::Start(len.saturating_sub(TAIL))).ok()?;
    let mut tail = Vec::new();
    file.take(TAIL).read_to_end(&mut tail).ok()?;
    // A writer killed mid-row leaves a line without its newline: the last whole line counts.
    let whole = &tail[..tail.iter().rposition(|&b| b == b'\n')?];
    let line = whole.rsplit(|&b| b == b'\n').next()?;
    let first = line.split(|&b| b == b',').next()?;
    std::str::from_utf8(first).ok()?.trim().parse().ok()
}

/// Newline-terminated lines of a file, read in blocks; a missing file has none.
#[expect(clippy::naive_bytecount, reason = "one pass over a block; not worth a crate")]
fn count_lines(path: &Path) -> usize {
    let Ok(mut file) = std::fs::File::open(path) else { return 0 };
    let mut block = vec![0u8; 64 * 1024];
    let mut lines = 0;
    loop {
        match file.read(&mut block) {
            Ok(0) | Err(_) => return lines,
            Ok(n) => lines += block[..n].iter().filter(|&&b| b == b'\n').count(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_whole_line_numbers_the_frames() {
        let dir = std::env::temp_dir().join(format!("pitwall-ws-{}", std::process::id()));
        let session = dir.join("20261221T101010Z_lake");
        std::fs::create_dir_all(&session).unwrap();
        std::fs::write(session.join(DRIVING_LOG), "a\nb\nc\n").unwrap();
        assert_eq!(frames_of(&session), 3, "no sidecar: the log's lines");
        std::fs::write(session.join(FRAMES), "frame,t\n0,0.0\n1,0.1\n2,0.2\n3,0.").unwrap();
        assert_eq!(frames_of(&session), 3, "the torn row is not counted");
        std::fs::write(session.join(FRAMES), "frame,t\n").unwrap();
        assert_eq!(frames_of(&session), 3, "a header alone falls back to the log");
        std::fs::write(session.join(EDITS), "{}\n{}\n").unwrap();
        let listed = sessions(&dir);
        assert_eq!(listed.len(), 1);
        assert_eq!((listed[0].frames, listed[0].revision), (3, 2));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn donkeycar_tubs_are_listed_with_their_manifests_record_count() {
        let dir = std::env::temp_dir().join(format!("pitwall-ws-tub-{}", std::process::id()));
        let tub = dir.join("tub_3_26-12-22");
        std::fs::create_dir_all(&tub).unwrap();
        std::fs::write(tub.join(tub::MANIFEST), crate::fuzzing::TUB_MANIFEST).unwrap();
        std::fs::create_dir_all(dir.join("not-a-session")).unwrap();
        let listed = sessions(&dir);
        assert_eq!(listed.len(), 1, "{listed:?}");
        assert_eq!((listed[0].name.as_str(), listed[0].frames), ("tub_3_26-12-22", 3));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
