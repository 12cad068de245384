//! Studies: the method's experiment (how many laps of expert data buy how much stable speed)
//! as one command. A study file ([`spec`]) expands into cells ([`plan`]), one per condition
//! and seed, each keyed by the settings that produce it, so that a finished cell is never
//! redone and a killed study resumes; [`report`] turns whatever cells are finished into the
//! method's tables beside its own ([`method`]); [`slurm`] writes the array job that runs the
//! cells on a cluster. Running cells is the command line's work (`pitwall study`).

pub mod folder;
pub mod method;
pub mod plan;
pub mod plots;
pub mod report;
mod sections;
pub mod slurm;
pub mod spec;

pub use folder::StudyFolder;
pub use plan::{Amount, Cell, cells};
pub use spec::{Judge, SpecError, Study};
