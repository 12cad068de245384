//! The lap panel's numbers: current lap time, last, best, the average of the last five, clean
//! laps, edge excursions and collisions, from the frames' ground truth.

use crate::link::LinkFrame;
use crate::sim::race::LapRecord;

/// Laps so far.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LapPanel {
    /// Completed laps, oldest first.
    pub completed: Vec<LapRecord>,
    /// The lap in progress.
    pub current: Option<LapRecord>,
    /// Time into the current lap.
    pub lap_time_s: Option<f64>,
    /// Whether the simulator times laps at all (the Unity sim does not).
    pub timed: bool,
}

impl LapPanel {
    /// Takes in a frame's laps and truth.
    pub fn update(&mut self, frame: &LinkFrame) {
        self.completed.extend(frame.laps.iter().copied());
        self.current = frame.current_lap;
        self.lap_time_s = frame.frame.truth.map(|t| t.lap_time_s);
        self.timed = frame.frame.truth.is_some();
    }

    /// The last completed lap's time.
    pub fn last(&self) -> Option<f64> {
        self.completed.last().map(|l| l.time_s)
    }

    /// The best completed lap's time.
    pub fn best(&self) -> Option<f64> {
        self.completed.iter().map(|l| l.time_s).min_by(f64::total_cmp)
    }

    /// The average of the last five completed laps (of fewer when fewer are done).
    pub fn average_last_five(&self) -> Option<f64> {
        let recent = &self.completed[self.completed.len().saturating_sub(5)..];
        (!recent.is_empty())
            .then(|| recent.iter().map(|l| l.time_s).sum::<f64>() / recent.len() as f64)
    }

    /// Laps without a collision (the method's criterion 1; excursions are counted, not failed).
    pub fn clean(&self) -> usize {
        self.completed.iter().filter(|l| l.is_clean()).count()
    }

    /// Edge excursions, completed laps and the current one.
    pub fn excursions(&self) -> u32 {
        self.all().map(|l| l.edge_excursions).sum()
    }

    /// Collisions, completed laps and the current one.
    pub fn collisions(&self) -> u32 {
        self.all().map(|l| l.collisions).sum()
    }

    fn all(&self) -> impl Iterator<Item = &LapRecord> {
        self.completed.iter().chain(self.current.as_ref())
    }
}
