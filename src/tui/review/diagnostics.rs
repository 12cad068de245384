//! Dataset diagnostics of a session as edited: the steering histogram, the share of frames near
//! zero steering, frames per lap, the deleted share, and a warning when the labels look
//! keyboard-quantised (a few exact values carry almost every frame: a network trained on them
//! learns a bang-bang policy).

use std::collections::BTreeMap;

use crate::recording::reader::Session;
use crate::recording::stats::{HISTOGRAM_BINS, NEAR_ZERO_STEERING};
use crate::recording::view::EffectiveView;

/// The numbers of the diagnostics panel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Diagnostics {
    /// Kept frames per steering bin, `HISTOGRAM_BINS` bins over -1..1.
    pub histogram: Vec<usize>,
    /// Share of kept frames with |steering| below [`NEAR_ZERO_STEERING`].
    pub near_zero: f64,
    /// Kept frames per lap number, for pitwall sessions.
    pub frames_per_lap: Vec<(u32, usize)>,
    /// Share of frames deleted.
    pub deleted: f64,
    /// Share of relabelled frames.
    pub relabelled: f64,
    /// Set when a handful of values carries most labels.
    pub quantised: Option<String>,
}

/// At most this many distinct steering values covering [`QUANTISED_SHARE`] of the frames
/// means the labels came from keys, not a stick.
const QUANTISED_VALUES: usize = 5;
const QUANTISED_SHARE: f64 = 0.9;

impl Diagnostics {
    /// Computes the panel for `view` of `session`.
    pub fn of(session: &Session, view: &EffectiveView) -> Self {
        let kept: Vec<_> = view.kept().collect();
        let n = kept.len().max(1) as f64;
        let mut histogram = vec![0; HISTOGRAM_BINS];
        let mut values: BTreeMap<i64, usize> = BTreeMap::new();
        let mut laps: BTreeMap<u32, usize> = BTreeMap::new();
        for f in &kept {
            let bin = (f64::midpoint(f.steering, 1.0) * HISTOGRAM_BINS as f64) as usize;
            histogram[bin.min(HISTOGRAM_BINS - 1)] += 1;
            *values.entry((f.steering * 1e4).round() as i64).or_default() += 1;
            if let Some(lap) =
                session.frames.get(f.index).and_then(|e| e.record.as_ref()).and_then(|r| r.lap)
            {
                *laps.entry(lap).or_default() += 1;
            }
        }
        let mut counts: Vec<usize> = values.values().copied().collect();
        counts.sort_unstable_by(|a, b| b.cmp(a));
        let top: usize = counts.iter().take(QUANTISED_VALUES).sum();
        let quantised = (kept.len() >= 50 && top as f64 >= QUANTISED_SHARE * n).then(|| {
            format!(
                "labels look keyboard-quantised: {} distinct steering values, the top {} carry {:.0}%",
                counts.len(),
                QUANTISED_VALUES.min(counts.len()),
                100.0 * top as f64 / n
            )
        });
        let frames = view.frames.len().max(1) as f64;
        Self {
            histogram,
            near_zero: kept.iter().filter(|f| f.steering.abs() < NEAR_ZERO_STEERING).count() as f64
                / n,
            frames_per_lap: laps.into_iter().collect(),
            deleted: view.frames.iter().filter(|f| f.deleted).count() as f64 / frames,
            relabelled: view.frames.iter().filter(|f| f.relabelled).count() as f64 / frames,
            quantised,
        }
    }
}
