//! The study's results from whatever cells are finished: one row per condition (the median
//! over seeds, with the range beside it) in the method's layout, the method's own table beside
//! it, and every cell and sweep row for `results.csv` and `results.json`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::method::{self, MethodRow};
use super::plan::{Amount, Cell, fmt_mph};
use super::spec::{Judge, Study};
use crate::eval::SweepReport;
use crate::files::read_json;
use crate::train::TrainReport;

/// What one finished training run of a cell left on disk (`train.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainDone {
    /// The training key it was run for.
    pub key: String,
    /// Frames of the recording used (center camera).
    pub frames: usize,
    /// The trainer's report.
    pub report: TrainReport,
}

/// What one finished sweep left on disk (`sweep-JUDGE-KEY.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepDone {
    /// The sweep key it was run for.
    pub key: String,
    /// The epoch its model kept.
    pub judge: Judge,
    /// The sweep.
    pub sweep: SweepReport,
}

/// One judged model of one cell, summarised as a table row of the method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// The highest speed that passed, mph.
    pub max_stable_speed_mph: Option<f64>,
    /// The ALT at that speed.
    pub alt_s: Option<f64>,
    /// No edge excursion at that speed.
    pub edge_clean: Option<bool>,
}

impl Outcome {
    /// The row of a sweep.
    pub fn of(sweep: &SweepReport) -> Self {
        let at = sweep.max_stable_speed_mph.and_then(|mph| {
            sweep.rows.iter().find(|r| r.set_speed_mph == Some(mph) && r.verdict.pass)
        });
        Self {
            max_stable_speed_mph: sweep.max_stable_speed_mph,
            alt_s: at.and_then(|r| r.alt_s),
            edge_clean: at.map(|r| r.edge_excursions == 0),
        }
    }
}

/// A cell as found on disk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellResult {
    /// The cell.
    pub cell: CellSummary,
    /// Its training, once finished.
    pub train: Option<TrainDone>,
    /// Its sweeps, by judged epoch, once finished.
    pub sweeps: BTreeMap<String, SweepDone>,
}

/// The parts of a cell a report needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellSummary {
    /// Plan index.
    pub id: usize,
    /// Training speed.
    pub speed_mph: f64,
    /// Amount of data.
    pub amount: Amount,
    /// Seed.
    pub seed: u64,
    /// Folder, relative to the study.
    pub dir: String,
}

impl CellResult {
    /// Reads what `cell` has finished in `study_dir`; a file of another key (a changed
    /// setting) or one that cannot be read counts as not finished.
    pub fn load(study_dir: &Path, cell: &Cell, judges: &[Judge]) -> Self {
        let train =
            read_json::<TrainDone>(&cell.train_done(study_dir)).filter(|t| t.key == cell.train_key);
        let mut sweeps = BTreeMap::new();
        for &judge in judges {
            if let Some(done) = read_json::<SweepDone>(&cell.sweep_done(study_dir, judge))
                .filter(|s| s.key == cell.sweep_key)
            {
                sweeps.insert(judge.name().to_owned(), done);
            }
        }
        let dir = cell.dir(study_dir);
        let dir = dir.strip_prefix(study_dir).unwrap_or(&dir).display().to_string();
        Self {
            cell: CellSummary {
                id: cell.id,
                speed_mph: cell.speed_mph,
                amount: cell.amount,
                seed: cell.seed,
                dir,
            },
            train,
            sweeps,
        }
    }

    /// Whether every step is done.
    pub fn finished(&self, judges: &[Judge]) -> bool {
        self.train.is_some() && judges.iter().all(|j| self.sweeps.contains_key(j.name()))
    }
}

/// One condition's row: the median over the seeds finished, with the range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConditionRow {
    /// Training speed.
    pub speed_mph: f64,
    /// Amount of data.
    pub amount: Amount,
    /// Judged epoch.
    pub judge: Judge,
    /// Seeds with a finished sweep.
    pub seeds: usize,
    /// Seeds planned.
    pub seeds_planned: usize,
    /// Mean center frames of the data (one camera).
    pub frames: Option<usize>,
    /// Median max stable speed over the seeds (a seed with none counts as 0).
    pub speed_median: Option<f64>,
    /// Lowest and highest.
    pub speed_range: Option<(f64, f64)>,
    /// Seeds that passed at some speed.
    pub passed: usize,
    /// Median ALT at each seed's max stable speed.
    pub alt_median: Option<f64>,
    /// Lowest and highest ALT.
    pub alt_range: Option<(f64, f64)>,
    /// Seeds whose run at their max stable speed had no edge excursion.
    pub edge_clean: usize,
}

/// The median of a non-empty list (the mean of the middle two for an even count).
pub fn median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    Some(if n % 2 == 1 { values[n / 2] } else { f64::midpoint(values[n / 2 - 1], values[n / 2]) })
}

fn range(values: &[f64]) -> Option<(f64, f64)> {
    let lo = values.iter().copied().min_by(f64::total_cmp)?;
    let hi = values.iter().copied().max_by(f64::total_cmp)?;
    Some((lo, hi))
}

/// The rows of a study: for each judged epoch, each condition in plan order.
pub fn rows(study: &Study, results: &[CellResult]) -> Vec<ConditionRow> {
    let mut out = Vec::new();
    for &judge in &study.train.judge {
        let mut conditions: Vec<(f64, Amount)> = Vec::new();
        for r in results {
            let c = (r.cell.speed_mph, r.cell.amount);
            if !conditions.contains(&c) {
                conditions.push(c);
            }
        }
        for (speed_mph, amount) in conditions {
            let cells: Vec<&CellResult> = results
                .iter()
                .filter(|r| r.cell.speed_mph == speed_mph && r.cell.amount == amount)
                .collect();
            let outcomes: Vec<Outcome> = cells
                .iter()
                .filter_map(|r| r.sweeps.get(judge.name()))
                .map(|s| Outcome::of(&s.sweep))
                .collect();
            let mut speeds: Vec<f64> =
                outcomes.iter().map(|o| o.max_stable_speed_mph.unwrap_or(0.0)).collect();
            let mut alts: Vec<f64> = outcomes.iter().filter_map(|o| o.alt_s).collect();
            let frames: Vec<usize> =
                cells.iter().filter_map(|r| r.train.as_ref().map(|t| t.frames)).collect();
            out.push(ConditionRow {
                speed_mph,
                amount,
                judge,
                seeds: outcomes.len(),
                seeds_planned: cells.len(),
                frames: (!frames.is_empty()).then(|| frames.iter().sum::<usize>() / frames.len()),
                speed_range: range(&speeds),
                speed_median: median(&mut speeds),
                passed: outcomes.iter().filter(|o| o.max_stable_speed_mph.is_some()).count(),
                alt_range: range(&alts),
                alt_median: median(&mut alts),
                edge_clean: outcomes.iter().filter(|o| o.edge_clean == Some(true)).count(),
            });
        }
    }
    out
}

fn with_range(median: Option<f64>, range: Option<(f64, f64)>, digits: usize) -> String {
    match (median, range) {
        (Some(m), Some((lo, hi))) if lo < hi => {
            format!("{m:.digits$} ({lo:.digits$}-{hi:.digits$})")
        }
        (Some(m), _) => format!("{m:.digits$}"),
        (None, _) => "-".into(),
    }
}

fn count(n: usize, of: usize) -> String {
    if n == of {
        "yes".into()
    } else if n == 0 {
        "no".into()
    } else {
        format!("{n} of {of}")
    }
}

/// `results.md`: the study's tables in the method's layout, the method's own beside them.
pub fn markdown(study: &Study, rows: &[ConditionRow], cells_done: usize, cells: usize) -> String {
    let mut out = format!("# Study `{}` on `{}`\n\n", study.name, study.track);
    let seeds: Vec<String> = study.seeds.iter().map(u64::to_string).collect();
    let _ = writeln!(
        out,
        "{cells_done} of {cells} cells finished. Seeds {}; {} epochs; the {}-lap protocol at {} mph. \
         Each row is the median over the seeds finished, with the range in brackets; a seed \
         that passed at no speed counts as 0 mph. ALT and the edge check are read at each \
         seed's max stable speed.\n",
        seeds.join(", "),
        study.train.epochs,
        study.eval.laps,
        study.eval.speeds_mph.iter().map(|s| fmt_mph(*s)).collect::<Vec<_>>().join(", ")
    );
    for &judge in &study.train.judge {
        let _ = writeln!(
            out,
            "## pitwall, the {} epoch's model\n",
            match judge {
                Judge::Best => "best validation",
                Judge::Last => "final",
            }
        );
        let _ = writeln!(
            out,
            "| Data | Frames | Speed (mph) | {} | ALT (sec) | Edge | Seeds |",
            match study.eval.laps {
                1 => "1 lap".to_owned(),
                n => format!("{n} laps"),
            }
        );
        out.push_str("|---|---:|---:|---|---:|---|---:|\n");
        for r in rows.iter().filter(|r| r.judge == judge) {
            let _ = writeln!(
                out,
                "| {} at {} mph | {} | {} | {} | {} | {} | {}/{} |",
                r.amount.label(),
                fmt_mph(r.speed_mph),
                r.frames.map_or_else(|| "-".into(), |f| f.to_string()),
                with_range(r.speed_median, r.speed_range, 0),
                if r.seeds == 0 { "-".into() } else { count(r.passed, r.seeds) },
                with_range(r.alt_median, r.alt_range, 1),
                if r.seeds == 0 || r.passed == 0 {
                    "-".into()
                } else {
                    count(r.edge_clean, r.passed)
                },
                r.seeds,
                r.seeds_planned
            );
        }
        out.push('\n');
    }
    if let Some((title, table)) = method::table(study.compare) {
        let _ = writeln!(out, "## The method's {title}\n");
        out.push_str(
            "| Laps | Speed (mph) | 5 laps | ALT (sec) | Edge |\n|---:|---:|---|---:|---|\n",
        );
        for MethodRow { laps, speed_mph, alt_s, edge } in table {
            let _ = writeln!(
                out,
                "| {laps} | {speed_mph} | yes | {alt_s} | {} |",
                if *edge { "yes" } else { "no" }
            );
        }
        out.push('\n');
    }
    out
}

/// One line of `results.csv`: a sweep row of a judged model of a cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CsvRow {
    /// Plan index.
    pub cell: usize,
    /// Training speed.
    pub train_speed_mph: f64,
    /// `laps` or `frames`.
    pub amount_kind: String,
    /// The amount.
    pub amount: usize,
    /// Seed.
    pub seed: u64,
    /// Judged epoch.
    pub judge: String,
    /// Center frames trained on.
    pub frames: Option<usize>,
    /// The sweep's set speed.
    pub eval_speed_mph: f64,
    /// Criterion 1.
    pub pass: bool,
    /// Completed laps.
    pub laps_completed: usize,
    /// ALT.
    pub alt_s: Option<f64>,
    /// Edge excursions.
    pub edge_excursions: u32,
    /// Seconds beyond an edge line.
    pub edge_time_s: f64,
    /// Top speed.
    pub max_speed_mph: f64,
    /// Why it passed or failed.
    pub verdict: String,
}

/// Every sweep row of every finished cell.
pub fn csv_rows(results: &[CellResult]) -> Vec<CsvRow> {
    let mut out = Vec::new();
    for r in results {
        let (kind, amount) = match r.cell.amount {
            Amount::Laps(n) => ("laps", n as usize),
            Amount::Frames(n) => ("frames", n),
            Amount::Dagger { round, .. } => ("dagger_round", round as usize),
            Amount::ExpertMatching { round } => ("expert_matching_round", round as usize),
        };
        for (judge, done) in &r.sweeps {
            for e in &done.sweep.rows {
                out.push(CsvRow {
                    cell: r.cell.id,
                    train_speed_mph: r.cell.speed_mph,
                    amount_kind: kind.into(),
                    amount,
                    seed: r.cell.seed,
                    judge: judge.clone(),
                    frames: r.train.as_ref().map(|t| t.frames),
                    eval_speed_mph: e.set_speed_mph.unwrap_or(e.speed_cap_mph),
                    pass: e.verdict.pass,
                    laps_completed: e.laps.len(),
                    alt_s: e.alt_s,
                    edge_excursions: e.edge_excursions,
                    edge_time_s: e.edge_time_s,
                    max_speed_mph: e.max_speed_mph,
                    verdict: e.verdict.reason.clone(),
                });
            }
        }
    }
    out
}
