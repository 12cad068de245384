//! The track file format: what a user writes by hand, as serde structs.
//!
//! A track is a TOML file. Distances are metres; positions along the lap (`from_m`, `to_m`) are
//! measured along the centerline from the start/finish line in the driving direction, and a range
//! whose `from_m` is larger than its `to_m` wraps over the line. Sides are `left` / `right` of the
//! driving direction, or `inner` / `outer` of the whole loop.
//!
//! ```toml
//! name = "oval"
//! description = "a small test oval"
//! width_m = 10.0          # edge line to edge line
//! lanes = 2               # dashed lines between lanes, solid edge lines
//! runoff_m = 12.0         # grass beyond each edge; leaving it is a collision
//! points = [[0, 0], [200, 0], [260, 60], [200, 120], [0, 120], [-60, 60]]  # centerline, closed
//!
//! [start]                 # start/finish line: the centerline point nearest this position
//! position = [100, 0]
//! heading_deg = 0         # driving direction there (0 = +x, 90 = +y)
//!
//! [[walls]]
//! side = "outer"
//! offset_m = 4.0          # beyond the edge line
//! height_m = 1.2
//! # from_m / to_m: omit both for a wall all the way round
//!
//! [curbs]
//! auto = true             # red/white curbs on both sides of every turn tighter than max_radius_m
//! max_radius_m = 300.0
//! width_m = 1.0
//! ranges = [{ side = "inner", from_m = 10, to_m = 80 }]
//!
//! [scenery]
//! seed = 7
//! trees_per_km = 40
//! billboards_per_km = 3
//! markers_every_m = 100   # distance boards beside the road
//! water = [{ side = "left", from_m = 300, to_m = 700 }]  # a lake beyond the run-off
//!
//! [world]                 # how the cameras see it (see `crate::sim::world`); omitted: clean
//! preset = "realistic"
//! ```

use serde::Deserialize;

/// A whole track file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackSpec {
    /// Short name, used on the command line.
    pub name: String,
    /// One line for humans.
    #[serde(default)]
    pub description: String,
    /// Paved width between the outer borders of the two edge lines.
    pub width_m: f64,
    /// Number of lanes; dashed lines separate them.
    #[serde(default = "default_lanes")]
    pub lanes: u32,
    /// Grass beyond each edge; a car beyond it has left the course.
    #[serde(default = "default_runoff")]
    pub runoff_m: f64,
    /// Centerline control points in driving order (reversed automatically if `start` says so),
    /// smoothed into a closed curve.
    pub points: Vec<[f64; 2]>,
    /// Start/finish line.
    pub start: StartSpec,
    /// Walls and barriers.
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    /// Curbs at the road edge.
    #[serde(default)]
    pub curbs: CurbSpec,
    /// Roadside objects and surroundings.
    #[serde(default)]
    pub scenery: ScenerySpec,
    /// Light, weather, wear and the camera's faults (`crate::sim::world`); omitted: `clean`.
    #[serde(default)]
    pub world: Option<crate::sim::world::WorldSpec>,
}

/// Where the start/finish line is and which way the cars go.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartSpec {
    /// Any point near the centerline; the line is at its projection.
    pub position: [f64; 2],
    /// Driving direction at the line, degrees counterclockwise from +x.
    pub heading_deg: f64,
}

/// Which side of the road something is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SideSpec {
    /// Left of the driving direction.
    Left,
    /// Right of the driving direction.
    Right,
    /// Towards the inside of the loop.
    Inner,
    /// Towards the outside of the loop.
    Outer,
    /// Both sides (curbs only).
    Both,
}

/// A wall or barrier along part or all of the lap.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// Side of the road.
    pub side: SideSpec,
    /// Distance beyond the edge line.
    #[serde(default = "default_wall_offset")]
    pub offset_m: f64,
    /// Height above the ground.
    #[serde(default = "default_wall_height")]
    pub height_m: f64,
    /// Start along the lap; omitted with `to_m` for a full lap.
    pub from_m: Option<f64>,
    /// End along the lap.
    pub to_m: Option<f64>,
}

/// A stretch of lap on one side.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SideRangeSpec {
    /// Side of the road.
    pub side: SideSpec,
    /// Start along the lap.
    pub from_m: f64,
    /// End along the lap.
    pub to_m: f64,
}

/// Curbs: automatic in the turns, plus explicit ranges.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurbSpec {
    /// Place curbs on both sides wherever the centerline radius is below `max_radius_m`.
    pub auto: bool,
    /// Turns tighter than this get automatic curbs.
    pub max_radius_m: f64,
    /// Width of the curb strip outside the edge line.
    pub width_m: f64,
    /// Extra curbs.
    pub ranges: Vec<SideRangeSpec>,
}

impl Default for CurbSpec {
    fn default() -> Self {
        Self { auto: true, max_radius_m: 250.0, width_m: 1.0, ranges: Vec::new() }
    }
}

/// Roadside objects, generated deterministically from `seed`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScenerySpec {
    /// Seed of the placement.
    pub seed: u64,
    /// Trees per kilometre of lap (both sides together).
    pub trees_per_km: f64,
    /// Billboards per kilometre of lap.
    pub billboards_per_km: f64,
    /// Spacing of distance boards; 0 for none.
    pub markers_every_m: f64,
    /// Stretches where water lies beyond the run-off.
    pub water: Vec<SideRangeSpec>,
}

impl Default for ScenerySpec {
    fn default() -> Self {
        Self {
            seed: 1,
            trees_per_km: 30.0,
            billboards_per_km: 2.0,
            markers_every_m: 100.0,
            water: Vec::new(),
        }
    }
}

fn default_lanes() -> u32 {
    2
}
fn default_runoff() -> f64 {
    12.0
}
fn default_wall_offset() -> f64 {
    4.0
}
fn default_wall_height() -> f64 {
    1.2
}
