//! Tracks: the file format ([`spec`]), the smoothed centerline ([`centerline`]), the render
//! lookup grid ([`field`]) and the resolved [`Track`] the simulator drives on.
//!
//! Built-in tracks are ordinary track files compiled into the binary; any other track loads
//! from a path. Everything along the lap is resolved here once (sides, wall and curb ranges,
//! scenery objects), so the physics and the renderer only ever read plain data.

pub mod centerline;
mod features;
pub mod field;
mod map;
mod profile;
mod scenery;
pub mod spec;

use std::path::Path;
use std::sync::{Arc, OnceLock};

pub use centerline::{Centerline, TrackPoint};
pub use features::{Curb, LapRange, ObjectKind, SceneryObject, Segment, SideSign, Wall};
use features::{segment_at, turn_ranges};
pub use field::TrackField;
pub use map::TrackMap;
use profile::build_profile;
pub use profile::{Profile, SideProfile};
use spec::{SideRangeSpec, SideSpec, TrackSpec};

use crate::sim::world::{World, WorldError};

/// Metres in a mile.
pub const METERS_PER_MILE: f64 = 1609.344;

/// The built-in tracks: name and file contents.
const BUILTIN: &[(&str, &str)] = &[
    ("speedway", include_str!("builtin/speedway.toml")),
    ("technical", include_str!("builtin/technical.toml")),
    ("lake", include_str!("builtin/lake.toml")),
];

/// Why a track could not be loaded. Every message names the file (or built-in) and the field.
#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    /// The file could not be read.
    #[error("cannot read track file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The file is not valid TOML for the track schema.
    #[error("track file {path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The TOML error, with line and column.
        message: String,
    },
    /// The file parsed but describes an impossible track.
    #[error("track file {path}: `{field}` {problem}")]
    Invalid {
        /// The file.
        path: String,
        /// The offending field.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
    /// Neither a built-in name nor an existing file.
    #[error("unknown track {name:?}: not a built-in track ({known}) and no such file")]
    Unknown {
        /// What the user asked for.
        name: String,
        /// The built-in names.
        known: String,
    },
}

/// A resolved track, ready to drive and render.
#[derive(Debug, Clone)]
pub struct Track {
    /// Short name.
    pub name: String,
    /// One line for humans.
    pub description: String,
    /// Paved width.
    pub width: f64,
    /// Number of lanes.
    pub lanes: u32,
    /// Grass beyond each edge.
    pub runoff: f64,
    /// The smoothed centerline, `s = 0` at the start/finish line.
    pub line: Centerline,
    /// Walls and barriers.
    pub walls: Vec<Wall>,
    /// Curbs.
    pub curbs: Vec<Curb>,
    /// Curb width.
    pub curb_width: f64,
    /// Stretches with water beyond the run-off.
    pub water: Vec<(SideSign, LapRange)>,
    /// Roadside objects.
    pub objects: Vec<SceneryObject>,
    /// How the cameras see it: light, weather, wear, the camera's faults.
    pub world: World,
    /// Walls, curbs and water per metre of lap, for O(1) lookups.
    profile: Vec<Profile>,
    /// The turns, in numbering order.
    turns: Vec<LapRange>,
    field: OnceLock<TrackField>,
}

/// How far from the origin a track's points may lie, metres.
const MAX_COORDINATE_M: f64 = 20_000.0;
/// The longest lap a track file may describe, metres (the Nordschleife is 20.8 km).
const MAX_LAP_M: f64 = 50_000.0;

impl Track {
    /// Names of the built-in tracks.
    pub fn builtin_names() -> Vec<&'static str> {
        BUILTIN.iter().map(|(n, _)| *n).collect()
    }

    /// A built-in track by name.
    pub fn builtin(name: &str) -> Result<Arc<Self>, TrackError> {
        let (_, text) = BUILTIN.iter().find(|(n, _)| *n == name).ok_or_else(|| {
            TrackError::Unknown { name: name.to_owned(), known: Self::builtin_names().join(", ") }
        })?;
        Self::from_toml(text, &format!("<built-in {name}>")).map(Arc::new)
    }

    /// A built-in name, or else a path to a track file.
    pub fn resolve(name_or_path: &str) -> Result<Arc<Self>, TrackError> {
        if BUILTIN.iter().any(|(n, _)| *n == name_or_path) {
            return Self::builtin(name_or_path);
        }
        let path = Path::new(name_or_path);
        if path.exists() {
            return Self::load(path).map(Arc::new);
        }
        Err(TrackError::Unknown {
            name: name_or_path.to_owned(),
            known: Self::builtin_names().join(", "),
        })
    }

    /// Loads a track file.
    pub fn load(path: &Path) -> Result<Self, TrackError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|source| TrackError::Io { path: shown.clone(), source })?;
        Self::from_toml(&text, &shown)
    }

    /// Parses and resolves track file text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, TrackError> {
        let spec: TrackSpec = toml::from_str(text)
            .map_err(|e| TrackError::Parse { path: origin.to_owned(), message: e.to_string() })?;
        Self::from_spec(&spec, origin)
    }

    /// Validates and resolves a parsed track.
    #[expect(
        clippy::too_many_lines,
        reason = "one linear pass of field checks, clearer in one place"
    )]
    pub fn from_spec(spec: &TrackSpec, origin: &str) -> Result<Self, TrackError> {
        let invalid = |field: &str, problem: String| TrackError::Invalid {
            path: origin.to_owned(),
            field: field.to_owned(),
            problem,
        };
        if !(3.0..=40.0).contains(&spec.width_m) {
            return Err(invalid(
                "width_m",
                format!("is {} m; it must be between 3 and 40", spec.width_m),
            ));
        }
        if !(1..=4).contains(&spec.lanes) {
            return Err(invalid("lanes", format!("is {}; it must be 1 to 4", spec.lanes)));
        }
        if !(0.5..=40.0).contains(&spec.runoff_m) {
            return Err(invalid(
                "runoff_m",
                format!("is {} m; it must be between 0.5 and 40", spec.runoff_m),
            ));
        }
        if spec.points.len() < 4 {
            return Err(invalid(
                "points",
                format!("has {} points; a closed track needs at least 4", spec.points.len()),
            ));
        }
        // The centerline is resampled every metre or so: a length bound is a memory bound.
        let mut perimeter = 0.0;
        for (i, p) in spec.points.iter().enumerate() {
            if !p[0].is_finite() || !p[1].is_finite() {
                return Err(invalid("points", format!("point {i} is not a finite number")));
            }
            if p[0].abs().max(p[1].abs()) > MAX_COORDINATE_M {
                return Err(invalid(
                    "points",
                    format!("point {i} lies beyond {MAX_COORDINATE_M} m of the origin"),
                ));
            }
            let next = spec.points[(i + 1) % spec.points.len()];
            perimeter += (p[0] - next[0]).hypot(p[1] - next[1]);
            if (p[0] - next[0]).hypot(p[1] - next[1]) < 0.5 {
                return Err(invalid(
                    "points",
                    format!("points {i} and {} are closer than 0.5 m", (i + 1) % spec.points.len()),
                ));
            }
        }
        if perimeter > MAX_LAP_M {
            return Err(invalid(
                "points",
                format!("make a lap of {:.0} km; at most {} km", perimeter / 1e3, MAX_LAP_M / 1e3),
            ));
        }
        if !spec.start.position.iter().all(|c| c.is_finite() && c.abs() <= MAX_COORDINATE_M) {
            return Err(invalid(
                "start.position",
                format!("must be finite and within {MAX_COORDINATE_M} m of the origin"),
            ));
        }
        let mut controls = spec.points.clone();
        let mut line = Centerline::from_controls(&controls, spec.start.position);
        let want = spec.start.heading_deg.to_radians();
        if centerline::wrap_angle(line.heading[0] - want).abs() > std::f64::consts::FRAC_PI_2 {
            controls.reverse();
            line = Centerline::from_controls(&controls, spec.start.position);
        }
        let start_offset = {
            let p = line.position(0.0);
            (p[0] - spec.start.position[0]).hypot(p[1] - spec.start.position[1])
        };
        if start_offset > 50.0 {
            return Err(invalid(
                "start.position",
                format!("is {start_offset:.0} m from the centerline; it must be within 50 m"),
            ));
        }
        let tightest = line.curvature.iter().map(|k| k.abs()).fold(0.0, f64::max);
        if tightest * (spec.width_m / 2.0 + 0.5) >= 1.0 {
            let at = line.curvature.iter().position(|k| k.abs() == tightest).unwrap_or(0);
            return Err(invalid(
                "points",
                format!(
                    "make a turn of radius {:.1} m at {:.0} m along the lap, tighter than half the track width",
                    1.0 / tightest,
                    at as f64 * line.spacing
                ),
            ));
        }
        let loop_sign = line.signed_area2().signum();
        let length = line.length;
        let side_of = |side: SideSpec| -> Vec<SideSign> {
            match side {
                SideSpec::Left => vec![1.0],
                SideSpec::Right => vec![-1.0],
                SideSpec::Inner => vec![loop_sign],
                SideSpec::Outer => vec![-loop_sign],
                SideSpec::Both => vec![1.0, -1.0],
            }
        };
        let range_of = |field: &str, from: f64, to: f64| -> Result<LapRange, TrackError> {
            for (name, v) in [("from_m", from), ("to_m", to)] {
                if !(0.0..=length).contains(&v) {
                    return Err(invalid(
                        &format!("{field}.{name}"),
                        format!("is {v} m; the lap is {length:.0} m long"),
                    ));
                }
            }
            Ok(LapRange { from, to })
        };
        let mut walls = Vec::new();
        for (i, w) in spec.walls.iter().enumerate() {
            let field = format!("walls[{i}]");
            if w.side == SideSpec::Both {
                return Err(invalid(
                    &format!("{field}.side"),
                    "cannot be `both`; write two walls".into(),
                ));
            }
            if !(0.0..=spec.runoff_m).contains(&w.offset_m) {
                return Err(invalid(
                    &format!("{field}.offset_m"),
                    format!(
                        "is {} m; it must lie within the run-off (0 to {} m)",
                        w.offset_m, spec.runoff_m
                    ),
                ));
            }
            if !(0.2..=10.0).contains(&w.height_m) {
                return Err(invalid(
                    &format!("{field}.height_m"),
                    format!("is {} m; it must be between 0.2 and 10", w.height_m),
                ));
            }
            let range = match (w.from_m, w.to_m) {
                (None, None) => LapRange::FULL,
                (Some(a), Some(b)) => range_of(&field, a, b)?,
                _ => {
                    return Err(invalid(
                        &field,
                        "needs both `from_m` and `to_m`, or neither".into(),
                    ));
                }
            };
            for side in side_of(w.side) {
                walls.push(Wall {
                    side,
                    offset: spec.width_m / 2.0 + w.offset_m,
                    height: w.height_m,
                    range,
                });
            }
        }
        let mut curbs = Vec::new();
        if spec.curbs.auto {
            for (_, range) in turn_ranges(&line, 1.0 / spec.curbs.max_radius_m, 0.0) {
                curbs.push(Curb { side: 1.0, range });
                curbs.push(Curb { side: -1.0, range });
            }
        }
        let sided = |list: &[SideRangeSpec],
                     field: &str|
         -> Result<Vec<(SideSign, LapRange)>, TrackError> {
            let mut out = Vec::new();
            for (i, r) in list.iter().enumerate() {
                let range = range_of(&format!("{field}[{i}]"), r.from_m, r.to_m)?;
                out.extend(side_of(r.side).into_iter().map(|s| (s, range)));
            }
            Ok(out)
        };
        curbs.extend(
            sided(&spec.curbs.ranges, "curbs.ranges")?
                .into_iter()
                .map(|(side, range)| Curb { side, range }),
        );
        let water = sided(&spec.scenery.water, "scenery.water")?;
        let world = match &spec.world {
            None => World::default(),
            Some(world) => world.resolve(origin).map_err(|e| match e {
                WorldError::OutOfRange { field, value, range, .. } => {
                    invalid(&format!("world.{field}"), format!("is {value}; it must be {range}"))
                }
                other => TrackError::Parse { path: origin.to_owned(), message: other.to_string() },
            })?,
        };
        let mut track = Self {
            name: spec.name.clone(),
            description: spec.description.clone(),
            width: spec.width_m,
            lanes: spec.lanes,
            runoff: spec.runoff_m,
            line,
            walls,
            curbs,
            curb_width: spec.curbs.width_m,
            water,
            objects: Vec::new(),
            world,
            profile: Vec::new(),
            turns: Vec::new(),
            field: OnceLock::new(),
        };
        let mut turns: Vec<LapRange> = turn_ranges(&track.line, 1.0 / 600.0, 30f64.to_radians())
            .into_iter()
            .map(|(_, r)| r)
            .collect();
        turns.sort_by(|a, b| a.from.total_cmp(&b.from));
        track.turns = turns;
        track.profile = build_profile(track.length(), &track.walls, &track.curbs, &track.water);
        track.objects = scenery::place(&track, &spec.scenery);
        Ok(track)
    }

    /// The same track seen in another world.
    pub fn in_world(&self, world: World) -> Arc<Self> {
        Arc::new(Self { world, ..self.clone() })
    }

    /// A built-in name or track file, in `world` when one is given (else the track's own).
    pub fn resolve_in(name_or_path: &str, world: Option<&World>) -> Result<Arc<Self>, TrackError> {
        let track = Self::resolve(name_or_path)?;
        Ok(match world {
            Some(w) if *w != track.world => track.in_world(w.clone()),
            _ => track,
        })
    }

    /// [`Self::resolve_in`] for a session: `seed` (when given) seeds the world, and a
    /// randomised world still without one takes `chosen()` (the session records it).
    pub fn resolve_for_session(
        name_or_path: &str,
        world: Option<&World>,
        seed: Option<u64>,
        chosen: impl FnOnce() -> u64,
    ) -> Result<Arc<Self>, TrackError> {
        let track = Self::resolve_in(name_or_path, world)?;
        let mut seeded = track.world.clone();
        if seed.is_some() {
            seeded.seed = seed;
        }
        let seeded = seeded.seeded(chosen);
        Ok(if seeded == track.world { track } else { track.in_world(seeded) })
    }

    /// Lap length in metres.
    pub fn length(&self) -> f64 {
        self.line.length
    }

    /// Lap length in miles.
    pub fn length_miles(&self) -> f64 {
        self.line.length / METERS_PER_MILE
    }

    /// The turns: stretches of more than 30 degrees of heading change with radius under 600 m.
    /// They are numbered from 1 in the order they start along the lap.
    pub fn turns(&self) -> &[LapRange] {
        &self.turns
    }

    /// The turn or straight at `s` along the lap.
    pub fn segment_at(&self, s: f64) -> Segment {
        segment_at(&self.turns, s.rem_euclid(self.length()))
    }

    /// Centre of lane `lane` (0 = leftmost) as a lateral offset.
    pub fn lane_center(&self, lane: u32) -> f64 {
        let lane_w = self.width / f64::from(self.lanes);
        self.width / 2.0 - lane_w * (f64::from(lane) + 0.5)
    }

    /// The render lookup grid, built on first use.
    pub fn field(&self) -> &TrackField {
        self.field.get_or_init(|| TrackField::build(&self.line))
    }

    /// Walls, curbs and water at `s` (resolved to the metre).
    #[inline]
    pub fn profile_at(&self, s: f64) -> Profile {
        let i = (s.max(0.0) as usize) % self.profile.len();
        self.profile[i]
    }

    /// The nearest wall face on `side` at `s`, as a lateral offset magnitude.
    pub fn wall_at(&self, s: f64, side: SideSign) -> Option<f64> {
        self.profile_at(s).side(side).wall.map(f64::from)
    }
}
