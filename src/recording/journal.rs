//! The edit journal, `edits.jsonl` (format in [`super::edits`]): one JSON line per revision,
//! appended and synced, replayed on open into the edits in effect and the undo and redo stacks.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::edits::Edit;
use super::{EDITS, RecordingError, clock};

/// What one journal line does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Change {
    /// An edit.
    Edit(Edit),
    /// Undoes the edit of this revision.
    Undo(u64),
    /// Re-applies the edit of this revision.
    Redo(u64),
}

/// One journal line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// The revision this line produces.
    pub rev: u64,
    /// When it was made, RFC 3339 UTC.
    pub at: String,
    /// What it does.
    #[serde(flatten)]
    pub change: Change,
}

/// The journal of one session, replayed.
#[derive(Debug, Clone, Default)]
pub struct Journal {
    path: PathBuf,
    entries: Vec<Entry>,
    /// Revisions of the edits in effect, oldest first.
    applied: Vec<u64>,
    /// Revisions of undone edits, the next to redo last.
    undone: Vec<u64>,
    /// A torn last line was found; it is cut off before the next append.
    torn_at: Option<u64>,
    /// The highest revision on any line, skipped ones included, so that a new line never
    /// reuses a number already in the file.
    highest_rev: u64,
}

impl Journal {
    /// Reads `edits.jsonl` in `dir` (an absent file is an empty journal), checking each edit's
    /// own values (see [`Journal::load_for`]).
    pub fn load(dir: &Path, warnings: &mut Vec<String>) -> Result<Self, RecordingError> {
        Self::load_for(dir, None, warnings)
    }

    /// Reads `edits.jsonl` in `dir`, checking every line with the rules a line is written under
    /// ([`Edit::validate`]: ordered, non-empty ranges inside the session's `frames` when known,
    /// bounded windows, sigmas and shifts, finite values). A line that fails, that is not JSON,
    /// or whose undo or redo does not follow, is skipped with a warning naming its line, so the
    /// session still opens with every other edit; a torn last line is dropped the same way.
    pub fn load_for(
        dir: &Path,
        frames: Option<usize>,
        warnings: &mut Vec<String>,
    ) -> Result<Self, RecordingError> {
        let path = dir.join(EDITS);
        let mut journal = Self { path: path.clone(), ..Self::default() };
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(journal),
            Err(source) => return Err(RecordingError::Io { path, source }),
        };
        let complete = text.rfind('\n').map_or(0, |i| i + 1);
        if complete < text.len() {
            let line = text[..complete].lines().count() + 1;
            warnings.push(format!("{EDITS} line {line}: incomplete last line dropped"));
            journal.torn_at = Some(complete as u64);
        }
        for (i, line) in text[..complete].lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let checked =
                serde_json::from_str::<Entry>(line).map_err(|e| e.to_string()).and_then(|entry| {
                    journal.highest_rev = journal.highest_rev.max(entry.rev);
                    if let Change::Edit(edit) = &entry.change {
                        edit.validate(frames.unwrap_or(usize::MAX)).map_err(|e| e.to_string())?;
                    }
                    journal.replay(entry)
                });
            if let Err(message) = checked {
                warnings.push(format!("{EDITS} line {}: skipped: {message}", i + 1));
            }
        }
        Ok(journal)
    }

    fn replay(&mut self, entry: Entry) -> Result<(), String> {
        if entry.rev <= self.revision() {
            return Err(format!("revision {} does not follow {}", entry.rev, self.revision()));
        }
        match &entry.change {
            Change::Edit(_) => {
                self.applied.push(entry.rev);
                self.undone.clear();
            }
            Change::Undo(rev) => {
                if self.applied.last() != Some(rev) {
                    return Err(format!("undo of revision {rev}, which is not the last edit"));
                }
                self.undone.extend(self.applied.pop());
            }
            Change::Redo(rev) => {
                if self.undone.last() != Some(rev) {
                    return Err(format!("redo of revision {rev}, which is not the last undo"));
                }
                self.applied.extend(self.undone.pop());
            }
        }
        self.entries.push(entry);
        Ok(())
    }

    /// The current revision: 0 before any edit.
    pub fn revision(&self) -> u64 {
        self.entries.last().map_or(0, |e| e.rev)
    }

    /// Every line, in order.
    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }

    /// The edits in effect, in the order they apply.
    pub fn applied(&self) -> impl Iterator<Item = &Edit> {
        self.applied.iter().filter_map(|rev| match &self.entry(*rev)?.change {
            Change::Edit(e) => Some(e),
            _ => None,
        })
    }

    fn entry(&self, rev: u64) -> Option<&Entry> {
        let i = self.entries.binary_search_by_key(&rev, |e| e.rev).ok()?;
        self.entries.get(i)
    }

    /// The edit that undo would take back.
    pub fn undoable(&self) -> Option<&Edit> {
        self.edit_at(*self.applied.last()?)
    }

    /// The edit that redo would re-apply.
    pub fn redoable(&self) -> Option<&Edit> {
        self.edit_at(*self.undone.last()?)
    }

    fn edit_at(&self, rev: u64) -> Option<&Edit> {
        match &self.entry(rev)?.change {
            Change::Edit(e) => Some(e),
            _ => None,
        }
    }

    /// Appends an edit, already validated against the session; returns the new revision.
    pub fn push(&mut self, edit: Edit) -> Result<u64, RecordingError> {
        self.append(Change::Edit(edit))
    }

    /// Undoes the last edit in effect; `None` when there is nothing to undo.
    pub fn undo(&mut self) -> Result<Option<u64>, RecordingError> {
        match self.applied.last() {
            Some(&rev) => self.append(Change::Undo(rev)).map(Some),
            None => Ok(None),
        }
    }

    /// Re-applies the last undone edit; `None` when there is nothing to redo.
    pub fn redo(&mut self) -> Result<Option<u64>, RecordingError> {
        match self.undone.last() {
            Some(&rev) => self.append(Change::Redo(rev)).map(Some),
            None => Ok(None),
        }
    }

    fn append(&mut self, change: Change) -> Result<u64, RecordingError> {
        let rev = self.revision().max(self.highest_rev) + 1;
        let entry = Entry { rev, at: clock::now_rfc3339(), change };
        let mut line = serde_json::to_string(&entry).map_err(|e| RecordingError::Invalid {
            path: self.path.clone(),
            message: e.to_string(),
        })?;
        line.push('\n');
        let io = RecordingError::io(&self.path);
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.path)
            .map_err(RecordingError::io(&self.path))?;
        if let Some(len) = self.torn_at.take() {
            // The fragment never became an edit; cut it so the new line starts cleanly.
            file.set_len(len).map_err(RecordingError::io(&self.path))?;
        }
        // One write of a whole line, synced: an edit is either in the journal or not.
        file.write_all(line.as_bytes()).and_then(|()| file.sync_data()).map_err(io)?;
        let rev = entry.rev;
        self.replay(entry)
            .map_err(|message| RecordingError::Invalid { path: self.path.clone(), message })?;
        Ok(rev)
    }
}
