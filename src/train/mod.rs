//! Training: the data set from sessions ([`dataset`]), augmentation ([`augment`]) and the
//! two-stage trainer ([`trainer`]).

pub mod augment;
pub mod dataset;
pub mod trainer;

pub use augment::Augment;
pub use dataset::{Dataset, DatasetConfig};
pub use trainer::{Stage, TrainConfig, TrainEvent, TrainReport, train};
