//! Editing a session from the library: an edit validated and appended to the journal, and,
//! for a donkeycar tub, its deletions then written where donkeycar reads them
//! ([`super::tub_write::sync_deletions`]). The review screen does the same through its desk.

use super::edits::Edit;
use super::reader::Session;

impl Session {
    /// Validates an edit against this session and appends it to the journal; for a tub, then
    /// writes its deletions into the manifest, where donkeycar reads them.
    pub fn edit(&mut self, edit: Edit) -> Result<u64, super::RecordingError> {
        edit.validate(self.frames.len())?;
        let rev = self.journal.push(edit)?;
        super::tub_write::sync_deletions(self, &self.journal)?;
        Ok(rev)
    }

    /// Undoes the journal's last edit in effect, as [`Session::edit`] does an edit.
    pub fn undo(&mut self) -> Result<Option<u64>, super::RecordingError> {
        let rev = self.journal.undo()?;
        super::tub_write::sync_deletions(self, &self.journal)?;
        Ok(rev)
    }
}
