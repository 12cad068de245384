//! Training: the data set from sessions ([`dataset`]), augmentation ([`augment`]), the
//! two-stage trainer ([`trainer`]) with its optimizer ([`adam`]), checkpoints
//! ([`checkpoint`]) and reports ([`report`]).

pub mod adam;
pub mod augment;
pub mod checkpoint;
pub mod dataset;
pub mod report;
mod stage;
pub mod trainer;

pub use augment::Augment;
pub use checkpoint::Checkpoint;
pub use dataset::{Dataset, DatasetConfig};
pub use report::{EpochReport, StageReport, TrainEvent, TrainReport};
pub use trainer::{Stage, TrainConfig, train};
