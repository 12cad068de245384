//! Max stable speed: the protocol at a list of set speeds, and the highest speed at which the
//! model passes criterion 1 (the rows of the method's Tables III and IV).

use std::path::Path;

use super::protocol::{EvalConfig, EvalReport, evaluate};

/// The sweep's rows and its answer.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SweepReport {
    /// One evaluation per speed, in the order run.
    pub rows: Vec<EvalReport>,
    /// The highest passing speed, mph.
    pub max_stable_speed_mph: Option<f64>,
}

/// The highest speed whose run passed, from `(speed, passed)` rows.
pub fn max_stable_speed(rows: impl IntoIterator<Item = (f64, bool)>) -> Option<f64> {
    rows.into_iter().filter(|(_, pass)| *pass).map(|(s, _)| s).max_by(f64::total_cmp)
}

/// Runs the protocol at each speed (speed cap = set speed, as the method's constant-speed runs).
pub fn sweep(
    path: &Path,
    config: &EvalConfig,
    speeds: &[f64],
    mut progress: impl FnMut(&EvalReport),
) -> anyhow::Result<SweepReport> {
    let mut rows = Vec::new();
    for &mph in speeds {
        let at = EvalConfig { set_speed_mph: Some(mph), speed_cap_mph: mph, ..config.clone() };
        let report = evaluate(path, &at)?;
        progress(&report);
        rows.push(report);
    }
    let max_stable_speed_mph = max_stable_speed(
        rows.iter().map(|r| (r.set_speed_mph.unwrap_or(r.speed_cap_mph), r.verdict.pass)),
    );
    Ok(SweepReport { rows, max_stable_speed_mph })
}
