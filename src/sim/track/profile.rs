//! Both sides of the road on a one-metre grid along the lap (curb, water, nearest wall), so the
//! physics and the renderer look a point up instead of scanning every wall and curb.

use super::features::{Curb, LapRange, SideSign, Wall};

/// What lies on one side of the road at some point of the lap.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SideProfile {
    /// A curb outside the edge line.
    pub curb: bool,
    /// Water beyond the run-off.
    pub water: bool,
    /// Lateral offset magnitude of the nearest wall face.
    pub wall: Option<f32>,
}

/// Both sides of the road at some point of the lap.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Profile {
    left: SideProfile,
    right: SideProfile,
}

impl Profile {
    /// The side with sign `side` (positive: left).
    pub fn side(&self, side: SideSign) -> &SideProfile {
        if side >= 0.0 { &self.left } else { &self.right }
    }
}

/// Resolves walls, curbs and water onto a one-metre grid along the lap.
pub(super) fn build_profile(
    length: f64,
    walls: &[Wall],
    curbs: &[Curb],
    water: &[(SideSign, LapRange)],
) -> Vec<Profile> {
    let n = length.ceil() as usize;
    (0..n)
        .map(|i| {
            let s = i as f64 + 0.5;
            let side = |sign: SideSign| SideProfile {
                curb: curbs.iter().any(|c| c.side == sign && c.range.contains(s)),
                water: water.iter().any(|(ws, r)| *ws == sign && r.contains(s)),
                wall: walls
                    .iter()
                    .filter(|w| w.side == sign && w.range.contains(s))
                    .map(|w| w.offset as f32)
                    .reduce(f32::min),
            };
            Profile { left: side(1.0), right: side(-1.0) }
        })
        .collect()
}
