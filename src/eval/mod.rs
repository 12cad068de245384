//! Evaluation: the method's 5-lap protocol ([`protocol`]), max-stable-speed sweeps ([`sweep`]),
//! and the workspace history that ties training data to models to results ([`history`]).

pub mod history;
pub mod plot;
pub mod protocol;
pub mod sweep;

pub use protocol::{EvalConfig, EvalReport, LapSummary, Verdict, evaluate, judge};
pub use sweep::{SweepReport, max_stable_speed, sweep};
