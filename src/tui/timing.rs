//! Frame timing and latencies for the drive screen's status bar and for `pitwall bench`.

use std::collections::VecDeque;

/// Frame timing and latencies for the status bar.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Timing {
    /// Arrival times of recent frames.
    pub frames: VecDeque<f64>,
    /// Key (or stick) to simulator, seconds.
    pub input_latency_s: Option<f64>,
    /// Frame to model decision, seconds.
    pub model_latency_s: Option<f64>,
    /// The painter's last screen (drawn and written), seconds.
    pub redraw_s: Option<f64>,
    /// Frames received.
    pub frames_received: u64,
}

impl Timing {
    /// Frames per second over the last two seconds.
    pub fn fps(&self) -> Option<f64> {
        let (first, last) = (self.frames.front()?, self.frames.back()?);
        (self.frames.len() >= 2 && last > first)
            .then(|| (self.frames.len() - 1) as f64 / (last - first))
    }
}
