//! `pitwall info`: what a session holds, from its index and effective view, without decoding
//! an image: frames, laps, duration and rate, cameras, missing images, who drove, label
//! statistics (the steering histogram and the share of near-zero steering that the method's
//! data guidelines watch), and the edit revision.

use serde::Serialize;

use super::reader::{Session, TimeSource};
use super::schema::ControlMode;

/// Steering within this of zero counts as "straight".
pub const NEAR_ZERO_STEERING: f64 = 0.02;
/// Histogram bins over -1..1.
pub const HISTOGRAM_BINS: usize = 20;

/// Summary of one session.
#[derive(Debug, Clone, Serialize)]
pub struct SessionStats {
    /// The folder.
    pub dir: String,
    /// Track, when recorded in session.toml.
    pub track: Option<String>,
    /// Simulator, when recorded.
    pub simulator: Option<String>,
    /// Frames in the index.
    pub frames: usize,
    /// Frames in the effective view (not deleted).
    pub kept_frames: usize,
    /// Frames deleted by edits.
    pub deleted_frames: usize,
    /// Frames whose labels were edited.
    pub relabelled_frames: usize,
    /// Rows whose images are missing.
    pub missing_images: usize,
    /// Laps driven, the last one possibly in part, when the sidecar knows.
    pub laps_driven: Option<u32>,
    /// Seconds from the first frame to the last.
    pub duration_s: f64,
    /// Frames per second, from the median frame interval.
    pub rate_hz: Option<f64>,
    /// Where frame times came from.
    pub times: TimeSource,
    /// Frames with a center, left and right image.
    pub cameras: CameraCounts,
    /// Frames per driver (pitwall sessions only).
    pub control: Option<ControlCounts>,
    /// Steering label statistics over the kept frames.
    pub steering: LabelStats,
    /// Throttle label statistics over the kept frames.
    pub throttle: LabelStats,
    /// The journal revision.
    pub edit_revision: u64,
    /// A writer has the session open, or was killed with it open.
    pub in_progress: bool,
    /// Problems found while reading.
    pub warnings: Vec<String>,
}

/// Frames per camera.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct CameraCounts {
    /// Center.
    pub center: usize,
    /// Left.
    pub left: usize,
    /// Right.
    pub right: usize,
}

/// Frames per driver.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct ControlCounts {
    /// The expert drove.
    pub manual: usize,
    /// The model drove.
    pub autonomous: usize,
    /// The expert took over from the model.
    pub intervention: usize,
    /// DAgger: the expert labelled while the model drove.
    pub dagger: usize,
}

/// Distribution of one label.
#[derive(Debug, Clone, Default, Serialize)]
pub struct LabelStats {
    /// Mean.
    pub mean: f64,
    /// Standard deviation.
    pub std: f64,
    /// Minimum.
    pub min: f64,
    /// Maximum.
    pub max: f64,
    /// Share of values within [`NEAR_ZERO_STEERING`] of zero.
    pub near_zero_share: f64,
    /// Counts in [`HISTOGRAM_BINS`] equal bins over -1..1 (values outside go to the end bins).
    pub histogram: Vec<usize>,
}

impl LabelStats {
    fn of(values: &[f64]) -> Self {
        let mut histogram = vec![0; HISTOGRAM_BINS];
        if values.is_empty() {
            return Self { histogram, ..Self::default() };
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        for v in values {
            let bin = ((v + 1.0) / 2.0 * HISTOGRAM_BINS as f64).floor();
            histogram[(bin.max(0.0) as usize).min(HISTOGRAM_BINS - 1)] += 1;
        }
        Self {
            mean,
            std: var.sqrt(),
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            near_zero_share: values.iter().filter(|v| v.abs() < NEAR_ZERO_STEERING).count() as f64
                / n,
            histogram,
        }
    }
}

impl SessionStats {
    /// Summarises `session` at its current edit revision.
    pub fn of(session: &Session) -> Self {
        let view = session.effective();
        let kept: Vec<_> = view.kept().collect();
        let steering: Vec<f64> = kept.iter().map(|f| f.steering).collect();
        let throttle: Vec<f64> = kept.iter().map(|f| f.throttle).collect();
        let mut cameras = CameraCounts::default();
        for f in &session.frames {
            cameras.center += usize::from(f.images[0].is_some());
            cameras.left += usize::from(f.images[1].is_some());
            cameras.right += usize::from(f.images[2].is_some());
        }
        let records: Vec<_> = session.frames.iter().filter_map(|f| f.record.as_ref()).collect();
        let control = (!records.is_empty()).then(|| {
            let mut c = ControlCounts::default();
            for r in &records {
                match r.control {
                    ControlMode::Manual => c.manual += 1,
                    ControlMode::Autonomous => c.autonomous += 1,
                    ControlMode::Intervention => c.intervention += 1,
                    ControlMode::Dagger => c.dagger += 1,
                }
            }
            c
        });
        let mut intervals: Vec<f64> =
            session.frames.windows(2).map(|w| w[1].t - w[0].t).filter(|d| *d > 0.0).collect();
        intervals.sort_by(f64::total_cmp);
        let rate_hz = intervals.get(intervals.len() / 2).map(|median| 1.0 / median);
        Self {
            dir: session.dir.display().to_string(),
            track: session.info.as_ref().and_then(|i| i.track.clone()),
            simulator: session.info.as_ref().map(|i| i.simulator.clone()),
            frames: session.len(),
            kept_frames: kept.len(),
            deleted_frames: session.len() - kept.len(),
            relabelled_frames: view.frames.iter().filter(|f| f.relabelled).count(),
            missing_images: session.frames.iter().filter(|f| !f.complete()).count(),
            laps_driven: records.iter().filter_map(|r| r.lap).max().map(|last| last + 1),
            duration_s: session.frames.last().map_or(0.0, |f| f.t)
                - session.frames.first().map_or(0.0, |f| f.t),
            rate_hz,
            times: session.times,
            cameras,
            control,
            steering: LabelStats::of(&steering),
            throttle: LabelStats::of(&throttle),
            edit_revision: view.revision,
            in_progress: session.lock.is_some(),
            warnings: session.warnings.clone(),
        }
    }
}
