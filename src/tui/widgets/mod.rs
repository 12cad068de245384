//! Widgets shared by the screens: the camera view, the dual gauges and wrapped text.

pub mod camera;
pub mod gauge;
pub mod text;
