//! The sessions of a workspace folder, for the picker that opens one in review (and, later,
//! the train screen): each folder holding a `driving_log.csv`, newest first.

use std::path::{Path, PathBuf};

use crate::recording::{DRIVING_LOG, EDITS};

/// One session, as the picker lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SessionSummary {
    /// The folder.
    pub path: PathBuf,
    /// Its name.
    pub name: String,
    /// Rows of its driving log.
    pub frames: usize,
    /// Lines of its edit journal (its revision).
    pub revision: usize,
}

fn lines(path: &Path) -> usize {
    std::fs::read(path).map_or(0, |b| b.split(|&c| c == b'\n').count().saturating_sub(1))
}

/// Sessions directly under `workspace`, newest name first; an unreadable folder lists nothing.
pub fn list(workspace: &Path) -> Vec<SessionSummary> {
    let Ok(entries) = std::fs::read_dir(workspace) else { return Vec::new() };
    let mut sessions: Vec<SessionSummary> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.join(DRIVING_LOG).is_file())
        .map(|path| SessionSummary {
            name: path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
            frames: lines(&path.join(DRIVING_LOG)),
            revision: lines(&path.join(EDITS)),
            path,
        })
        .collect();
    // Session names start with their UTC stamp, so name order is time order.
    sessions.sort_by(|a, b| b.name.cmp(&a.name));
    sessions
}
