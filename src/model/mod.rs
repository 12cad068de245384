//! The model: PilotNet with one convolutional backbone and two heads ([`pilotnet`]), the
//! preprocessing shared by training and inference ([`preprocess`]), self-describing model files
//! ([`file`]), driving with a model ([`pilot`]), the backbone's CPU convolution ([`conv`]) and
//! the allocator setting that keeps its buffers between batches ([`memory`]); how many threads
//! its kernels use is [`crate::threads`].

pub mod conv;
pub mod file;
pub mod head;
pub mod memory;
pub mod pilot;
pub mod pilotnet;
pub mod preprocess;
pub mod recorded;

pub use file::{Model, ModelError, ModelMeta, TrainedHeads};

/// The compute device of every tensor pitwall makes: the one place to change for a GPU build
/// (candle's `cuda` feature), which CI cannot build and so is not offered yet.
pub fn device() -> candle_core::Device {
    candle_core::Device::Cpu
}
pub use pilot::{Decision, Pilot, PilotEvent, PilotFrame, Policy, Prediction};
pub use pilotnet::{HeadKind, PilotNet};
pub use preprocess::{Input, PreprocessSpec, Preprocessor};
