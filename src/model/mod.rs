//! The model: PilotNet with one convolutional backbone and two heads ([`pilotnet`]), the
//! preprocessing shared by training and inference ([`preprocess`]), self-describing model files
//! ([`file`]) and driving with a model ([`pilot`]).

pub mod file;
pub mod pilot;
pub mod pilotnet;
pub mod preprocess;

pub use file::{Model, ModelError, ModelMeta};
pub use pilot::{Decision, Pilot, PilotEvent, PilotFrame, Policy, Prediction};
pub use pilotnet::{HeadKind, PilotNet};
pub use preprocess::{Input, PreprocessSpec, Preprocessor};
