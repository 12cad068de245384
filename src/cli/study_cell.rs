//! One cell of a study, run to the end: its steps in order ([`super::study_steps`]), each
//! skipped when its result is there, under a lock on the cell's folder; and, for a DAgger
//! round, the earlier rounds it trains on, run first when nobody has.

use std::path::{Path, PathBuf};

use anyhow::Context as _;

use super::study_steps::{
    Audience, Reporter, ensure_recording, lock, ride_along, sweep_judged, train,
};
use crate::files::read_json;
use crate::study::plan::Amount;
use crate::study::report::TrainDone;
use crate::study::{Cell, Study, StudyFolder};
use crate::train::dataset::Limit;

pub(super) use super::study_steps::CellProgress;

/// A cell's units of work: its recording, each epoch, each sweep speed of each judged model.
pub(super) fn units(study: &Study, cell: &Cell) -> u64 {
    1 + u64::from(study.train.epochs_total())
        + (study.train.judge.len() * cell.sweep_mph.len()) as u64
        + u64::from(rides_along(study, cell))
}

/// Whether the cell ends by letting its model drive the next DAgger round's laps.
fn rides_along(study: &Study, cell: &Cell) -> bool {
    match (cell.amount, &study.dagger) {
        (Amount::Dagger { round, .. }, Some(d)) => round < d.iterations,
        _ => false,
    }
}

/// Ends the process when stdin closes: the `pitwall study` that started this cell has gone
/// (killed, even), and an orphaned cell must not race the next run's copy of itself.
fn exit_with_parent() {
    let _ = std::thread::Builder::new().name("parent-watch".into()).spawn(|| {
        let _ = std::io::copy(&mut std::io::stdin().lock(), &mut std::io::sink());
        std::process::exit(3);
    });
}

pub(super) fn run_cell(opened: &StudyFolder, cell: &Cell, progress: bool) -> anyhow::Result<()> {
    if progress {
        exit_with_parent();
    }
    let audience = if progress { Audience::Runner } else { Audience::Person };
    run_steps(opened, cell, &mut Reporter::new(audience, units(&opened.study, cell)))?;
    if progress {
        println!("{}", serde_json::to_string(&CellProgress::Finished)?);
    }
    Ok(())
}

/// Runs what `cell` has not finished, under its lock.
fn run_steps(opened: &StudyFolder, cell: &Cell, say: &mut Reporter) -> anyhow::Result<()> {
    let (dir, study) = (&opened.dir, &opened.study);
    let cell_dir = cell.dir(dir);
    std::fs::create_dir_all(&cell_dir)
        .with_context(|| format!("cannot create {}", cell_dir.display()))?;
    let _cell_lock = lock(&cell_dir.join(".lock"))?;
    let data = ensure_recording(opened, cell)?;
    say.say(1, format!("{}: data recorded", cell.condition()));
    if read_json::<TrainDone>(&cell.train_done(dir)).is_some_and(|t| t.key == cell.train_key) {
        let epochs = u64::from(study.train.epochs_total());
        say.say(epochs, format!("{}: trained before", cell.condition()));
    } else {
        let (sessions, limit) = training_data(opened, cell, &data)?;
        train(study, cell, dir, &sessions, limit, say)?;
    }
    for &judge in &study.train.judge {
        sweep_judged(opened, cell, judge, say)?;
    }
    if rides_along(study, cell) {
        ride_along(opened, cell)?;
        say.say(1, format!("{}: ride-along recorded", cell.condition()));
    }
    Ok(())
}

/// The DAgger cell of the same seed and speed at `round`.
fn dagger_cell<'a>(opened: &'a StudyFolder, cell: &Cell, round: u32) -> anyhow::Result<&'a Cell> {
    opened
        .cells
        .iter()
        .find(|c| {
            c.seed == cell.seed
                && c.speed_mph == cell.speed_mph
                && matches!(c.amount, Amount::Dagger { round: r, .. } if r == round)
        })
        .with_context(|| format!("the study has no DAgger round {round} for {}", cell.condition()))
}

/// Runs another cell this one needs (an earlier DAgger round), unless it is finished; its
/// lock makes a copy running elsewhere do the work while this one waits.
fn ensure_cell(
    opened: &StudyFolder,
    needed: &Cell,
    finished: impl Fn() -> bool,
) -> anyhow::Result<()> {
    if finished() {
        return Ok(());
    }
    run_steps(opened, needed, &mut Reporter::new(Audience::Nested, units(&opened.study, needed)))
}

/// The sessions a cell trains on and how much of each.
fn training_data(
    opened: &StudyFolder,
    cell: &Cell,
    data: &Path,
) -> anyhow::Result<(Vec<PathBuf>, Limit)> {
    let dir = &opened.dir;
    Ok(match cell.amount {
        Amount::Laps(n) => (vec![data.to_owned()], Limit::Laps(n)),
        Amount::Frames(n) => (vec![data.to_owned()], Limit::Frames(n)),
        Amount::Dagger { expert_laps, round } => {
            let mut sessions = vec![data.to_owned()];
            for earlier in 0..round {
                let previous = dagger_cell(opened, cell, earlier)?;
                let ride = previous.ride_along_dir(dir);
                ensure_cell(opened, previous, || ride.join("recorded.json").exists())?;
                sessions.push(ride);
            }
            (sessions, Limit::Laps(expert_laps))
        }
        Amount::ExpertMatching { round } => {
            let matched = dagger_cell(opened, cell, round)?;
            let trained = || {
                read_json::<TrainDone>(&matched.train_done(dir))
                    .filter(|t| t.key == matched.train_key)
            };
            ensure_cell(opened, matched, || trained().is_some())?;
            let frames = trained().map(|t| t.frames).with_context(|| {
                format!("DAgger round {round} left no training report to match")
            })?;
            (vec![data.to_owned()], Limit::Frames(frames))
        }
    })
}
