//! Widgets shared by the screens: the camera view and the dual gauges.

pub mod camera;
pub mod gauge;
