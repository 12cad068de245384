//! The study's plots: max stable speed and ALT against the amount of data, every seed as a
//! point and the median over seeds as a line, per training speed, with the method's own points
//! beside them. Against laps for the lap-count conditions, against frames trained on when the
//! study has frame budgets (the same data at different speeds).

use super::method;
use super::plan::Amount;
use super::report::{CellResult, ConditionRow, Outcome};
use super::spec::Study;
use crate::plot::{Figure, Mark, Series};

/// Which quantity a figure plots.
#[derive(Clone, Copy)]
enum Quantity {
    Speed,
    Alt,
}

impl Quantity {
    fn of_outcome(self, o: &Outcome) -> Option<f64> {
        match self {
            // A seed that passed at no speed is a point at 0 mph, as in the tables' medians.
            Self::Speed => Some(o.max_stable_speed_mph.unwrap_or(0.0)),
            Self::Alt => o.alt_s,
        }
    }

    fn of_row(self, r: &ConditionRow) -> Option<f64> {
        match self {
            Self::Speed => r.speed_median,
            Self::Alt => r.alt_median,
        }
    }
}

/// The x of a cell or condition: laps for lap counts, frames trained on for budgets.
fn x_of(amount: Amount, frames: Option<usize>, by_frames: bool) -> Option<f64> {
    match (amount, by_frames) {
        (Amount::Laps(n), false) => Some(f64::from(n)),
        (_, true) => frames.map(|f| f as f64),
        (Amount::Frames(_) | Amount::Dagger { .. } | Amount::ExpertMatching { .. }, false) => None,
    }
}

fn figure(
    study: &Study,
    results: &[CellResult],
    rows: &[ConditionRow],
    q: Quantity,
    by_frames: bool,
) -> Figure {
    let judge = study.train.judge[0];
    let mut series = Vec::new();
    // One colour per training speed and arm (DAgger or expert data alone), in plan order.
    let mut groups: Vec<(f64, &str)> = Vec::new();
    for r in results {
        let group = (r.cell.speed_mph, r.cell.amount.arm());
        if !groups.contains(&group) {
            groups.push(group);
        }
    }
    let dagger = study.dagger.is_some();
    for (color, (speed, arm)) in groups.into_iter().enumerate() {
        let seeds = results
            .iter()
            .filter(|r| r.cell.speed_mph == speed && r.cell.amount.arm() == arm)
            .filter_map(|r| {
                let x = x_of(r.cell.amount, r.train.as_ref().map(|t| t.frames), by_frames)?;
                let done = r.sweeps.get(judge.name())?;
                Some((x, q.of_outcome(&Outcome::of(&done.sweep))?))
            })
            .collect();
        let mut median: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.judge == judge && r.speed_mph == speed && r.amount.arm() == arm)
            .filter_map(|r| Some((x_of(r.amount, r.frames, by_frames)?, q.of_row(r)?)))
            .collect();
        median.sort_by(|a, b| a.0.total_cmp(&b.0));
        let at = if dagger {
            format!("{arm}, data at {}", super::plan::fmt_mph(speed))
        } else {
            format!("data at {}", super::plan::fmt_mph(speed))
        };
        series.push(Series {
            label: format!("a seed, {at} mph"),
            points: seeds,
            mark: Mark::Dot,
            color,
        });
        series.push(Series {
            label: format!("median, {at} mph"),
            points: median,
            mark: Mark::Line,
            color,
        });
    }
    if let (Some((title, table)), false) = (method::table(study.compare), by_frames) {
        let points = table
            .iter()
            .map(|r| {
                (
                    f64::from(r.laps),
                    match q {
                        Quantity::Speed => r.speed_mph,
                        Quantity::Alt => r.alt_s,
                    },
                )
            })
            .collect();
        series.push(Series {
            label: format!("the method's {title}"),
            points,
            mark: Mark::Cross,
            color: 4,
        });
    }
    let (what, unit) = match q {
        Quantity::Speed => ("Max stable speed", "max stable speed (mph)"),
        Quantity::Alt => ("Average lap time at the max stable speed", "ALT (s)"),
    };
    Figure {
        title: format!("{what}: {} on {}, {} model", study.name, study.track, judge.name()),
        x_label: if by_frames {
            "frames of training data (center camera)"
        } else {
            "laps of expert data"
        }
        .into(),
        y_label: unit.into(),
        series,
        empty_note: match q {
            Quantity::Speed => "no cell has finished its sweep yet",
            Quantity::Alt => "no finished cell has passed at any speed",
        }
        .into(),
        legend_low: matches!(q, Quantity::Speed),
        y_top: match q {
            Quantity::Speed => study.eval.speeds_mph.iter().copied().reduce(f64::max),
            Quantity::Alt => None,
        },
    }
}

/// The study's figures, each with its file stem under `plots/`.
pub fn figures(
    study: &Study,
    results: &[CellResult],
    rows: &[ConditionRow],
) -> Vec<(String, Figure)> {
    let mut out = Vec::new();
    let mut axes = Vec::new();
    if !study.conditions.laps.is_empty() {
        axes.push((false, "laps"));
    }
    if !study.conditions.frames.is_empty() || study.dagger.is_some() {
        axes.push((true, "frames"));
    }
    for (by_frames, axis) in axes {
        out.push((
            format!("speed-vs-{axis}"),
            figure(study, results, rows, Quantity::Speed, by_frames),
        ));
        out.push((
            format!("alt-vs-{axis}"),
            figure(study, results, rows, Quantity::Alt, by_frames),
        ));
    }
    out
}
