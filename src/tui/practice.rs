//! A practice run's state on the drive screen: the stretch before a failure that the car goes
//! back to after each try, and which recorded frames the try in progress began at, for its
//! `practice-N` tag. The drive screen's `practice` action runs it (see `tui::drive::practice`).

use crate::sim::practice::Stretch;

/// A stretch being practised.
#[derive(Debug, Clone, PartialEq)]
pub struct PracticeRun {
    /// The stretch, and the failure it leads to.
    pub stretch: Stretch,
    /// Practice started the recording (and so stops it at the end).
    pub started_recording: bool,
    /// The recording's first frame of the try in progress, once one is recorded.
    pub try_from: Option<usize>,
    /// Tries that ended.
    pub tries: u32,
    /// Tries that drove the stretch without a collision.
    pub cleared: u32,
}
