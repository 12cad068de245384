//! Screens. The drive screen is the first; review, train and laps arrive with their issues.

pub mod drive;
pub mod overlays;
