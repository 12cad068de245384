//! Max stable speed: the protocol at a list of set speeds, and the highest speed at which the
//! model passes criterion 1 (the rows of the method's Tables III and IV), several speeds at a
//! time.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

use super::protocol::{EvalConfig, EvalReport, evaluate};
use crate::threads::{cores, with_cores};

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

/// Runs the protocol at each speed (speed cap = set speed, as the method's constant-speed runs),
/// up to `jobs` speeds at a time, each on its own thread with an equal share of the cores, so
/// that together they use [`cores`] once. Each run is deterministic and independent of the
/// others, so the rows are those of one speed after the other. `progress` sees each report as
/// it finishes (on the calling thread); the rows come back in the order of `speeds`. The first
/// error stops new runs from starting and is returned once the running ones end.
pub fn sweep(
    path: &Path,
    config: &EvalConfig,
    speeds: &[f64],
    jobs: usize,
    mut progress: impl FnMut(&EvalReport),
) -> anyhow::Result<SweepReport> {
    let jobs = jobs.clamp(1, speeds.len().max(1));
    let threads = (cores() / jobs).max(1);
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let (done, finished) = mpsc::channel();
    let mut rows: Vec<Option<EvalReport>> = vec![None; speeds.len()];
    let mut first_error = None;
    std::thread::scope(|scope| -> anyhow::Result<()> {
        for job in 0..jobs {
            let (next, failed, done) = (&next, &failed, done.clone());
            std::thread::Builder::new().name(format!("sweep-{job}")).spawn_scoped(
                scope,
                move || {
                    while !failed.load(Ordering::SeqCst) {
                        let i = next.fetch_add(1, Ordering::SeqCst);
                        let Some(&mph) = speeds.get(i) else { break };
                        let at = EvalConfig {
                            set_speed_mph: Some(mph),
                            speed_cap_mph: mph,
                            ..config.clone()
                        };
                        let result = with_cores(threads, || evaluate(path, &at));
                        failed.fetch_or(result.is_err(), Ordering::SeqCst);
                        if done.send((i, result)).is_err() {
                            break;
                        }
                    }
                },
            )?;
        }
        drop(done);
        for (i, result) in finished {
            match result {
                Ok(report) => {
                    progress(&report);
                    rows[i] = Some(report);
                }
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        Ok(())
    })?;
    if let Some(e) = first_error {
        return Err(e);
    }
    let rows: Vec<EvalReport> = rows.into_iter().flatten().collect();
    let max_stable_speed_mph = max_stable_speed(
        rows.iter().map(|r| (r.set_speed_mph.unwrap_or(r.speed_cap_mph), r.verdict.pass)),
    );
    Ok(SweepReport { rows, max_stable_speed_mph })
}
