//! What lies along the lap, resolved from the track file: stretches of lap, walls, curbs and
//! scenery objects, and the turns found from the centerline's curvature (curbs follow them).

use super::centerline::Centerline;

/// A stretch of the lap by what it is: a numbered turn, or the straight after one. Turns are
/// numbered from 1 in the order they start along the lap from the start/finish line.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Segment {
    /// Turn N.
    Turn(u32),
    /// The straight after turn N (`None`: before the first turn, or a track without turns).
    Straight(Option<u32>),
}

impl std::fmt::Display for Segment {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Turn(n) => write!(f, "turn {n}"),
            Self::Straight(Some(n)) => write!(f, "straight after turn {n}"),
            Self::Straight(None) => f.write_str("straight"),
        }
    }
}

/// The segment at `s` given the lap's turns in numbering order.
pub(super) fn segment_at(turns: &[LapRange], s: f64) -> Segment {
    if let Some(i) = turns.iter().position(|r| r.contains(s)) {
        return Segment::Turn(i as u32 + 1);
    }
    // The last turn that started before `s`; before the first one, the lap's last turn (the
    // straight through the start/finish line follows it).
    let before = turns.iter().rposition(|r| r.from <= s).or(turns.len().checked_sub(1));
    Segment::Straight(before.map(|i| i as u32 + 1))
}

/// A side of the road, resolved: `+1.0` is left of the driving direction, `-1.0` right.
pub type SideSign = f64;

/// A stretch of lap, possibly wrapping over the start/finish line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LapRange {
    /// Start along the lap.
    pub from: f64,
    /// End along the lap (smaller than `from` when the range wraps).
    pub to: f64,
}

impl LapRange {
    /// The whole lap.
    pub const FULL: Self = Self { from: 0.0, to: f64::INFINITY };

    /// Whether `s` (in `[0, length)`) lies in the range.
    pub fn contains(&self, s: f64) -> bool {
        if self.from <= self.to {
            s >= self.from && s <= self.to
        } else {
            s >= self.from || s <= self.to
        }
    }
}

/// A wall, resolved to a signed side and an offset from the centerline.
#[derive(Debug, Clone, Copy)]
pub struct Wall {
    /// Which side.
    pub side: SideSign,
    /// Distance of the wall face from the centerline.
    pub offset: f64,
    /// Height.
    pub height: f64,
    /// Where along the lap.
    pub range: LapRange,
}

/// A curb strip outside an edge line.
#[derive(Debug, Clone, Copy)]
pub struct Curb {
    /// Which side.
    pub side: SideSign,
    /// Where along the lap.
    pub range: LapRange,
}

/// What a roadside object looks like.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectKind {
    /// A conifer.
    Tree,
    /// A billboard on two posts.
    Billboard,
    /// A distance board.
    Marker,
}

/// A roadside object standing on the ground.
#[derive(Debug, Clone, Copy)]
pub struct SceneryObject {
    /// What it is.
    pub kind: ObjectKind,
    /// World position of its foot.
    pub position: [f64; 2],
    /// Width and height in metres.
    pub size: [f64; 2],
    /// Colour variation in `[0, 1)`.
    pub tint: f64,
}

/// Contiguous stretches where `|curvature| >= min_curvature` turning one way, merged across gaps
/// under 30 m, keeping those whose heading change exceeds `min_angle`.
pub(super) fn turn_ranges(
    line: &Centerline,
    min_curvature: f64,
    min_angle: f64,
) -> Vec<(f64, LapRange)> {
    let n = line.len();
    let sign_at = |i: usize| {
        let k = line.curvature[i % n];
        if k.abs() >= min_curvature { k.signum() } else { 0.0 }
    };
    // Start scanning at a sample outside any turn so no turn is split by the wrap.
    let Some(first_straight) = (0..n).find(|&i| sign_at(i) == 0.0) else {
        return vec![(line.curvature[0].signum(), LapRange::FULL)];
    };
    let mut runs: Vec<(f64, usize, usize)> = Vec::new();
    let mut i = first_straight;
    while i < first_straight + n {
        let sign = sign_at(i);
        if sign == 0.0 {
            i += 1;
            continue;
        }
        let start = i;
        while i < first_straight + n && sign_at(i) == sign {
            i += 1;
        }
        let gap_ok = runs
            .last()
            .is_some_and(|&(ls, _, le)| ls == sign && (start - le) as f64 * line.spacing < 30.0);
        if gap_ok {
            runs.last_mut().expect("checked above").2 = i;
        } else {
            runs.push((sign, start, i));
        }
    }
    runs.into_iter()
        .filter(|&(_, a, b)| {
            (a..b).map(|k| line.curvature[k % n].abs() * line.spacing).sum::<f64>() >= min_angle
        })
        .map(|(sign, a, b)| {
            (
                sign,
                LapRange { from: (a % n) as f64 * line.spacing, to: (b % n) as f64 * line.spacing },
            )
        })
        .collect()
}
