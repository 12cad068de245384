//! One cell of a study: its recording (made once per data key and shared by every cell that
//! trains on a prefix of it), its training, and a sweep per judged epoch. Each step ends by
//! renaming its result into place (the recording's folder, `train.json`, `sweep-*.json`), so a
//! process killed at any moment leaves either a finished step or one that is redone; training
//! goes on from its per-epoch checkpoint.

use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context as _;

use super::{ExpertArgs, LineArg, RecordArgs, RecordCamerasArg, StageArg, TrainArgs};
use crate::eval::{EvalConfig, history, sweep};
use crate::sim::track::Track;
use crate::study::plan::Amount;
use crate::study::report::{SweepDone, TrainDone};
use crate::study::spec::{Cameras, Judge, Line, StudyStage};
use crate::study::{Cell, Study, StudyFolder};

/// What a cell tells `pitwall study` on stdout, one JSON object a line.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub(super) enum CellProgress {
    /// Work done so far, in the cell's units (see [`units`]).
    Step {
        /// Units done.
        done: u64,
        /// Units in the cell.
        total: u64,
        /// What it is doing.
        what: String,
    },
    /// The cell finished.
    Finished,
}

/// A cell's units of work: its recording, each epoch, each sweep speed of each judged model.
pub(super) fn units(study: &Study, cell: &Cell) -> u64 {
    let stages = match study.train.stage {
        StudyStage::Steering => 1,
        StudyStage::Both => 2,
    };
    let ride_along = u64::from(rides_along(study, cell));
    1 + u64::from(study.train.epochs) * stages
        + (study.train.judge.len() * cell.sweep_mph.len()) as u64
        + ride_along
}

/// Whether the cell ends by letting its model drive the next DAgger round's laps.
fn rides_along(study: &Study, cell: &Cell) -> bool {
    match (cell.amount, &study.dagger) {
        (Amount::Dagger { round, .. }, Some(d)) => round < d.iterations,
        _ => false,
    }
}

struct Reporter {
    json: bool,
    /// Steps of another cell run on this one's behalf go to stderr, not to the runner.
    nested: bool,
    done: u64,
    total: u64,
}

impl Reporter {
    fn say(&mut self, add: u64, what: String) {
        self.done = (self.done + add).min(self.total);
        if self.nested {
            eprintln!("[{}/{}] {what}", self.done, self.total);
        } else if self.json {
            let line = CellProgress::Step { done: self.done, total: self.total, what };
            println!("{}", serde_json::to_string(&line).unwrap_or_default());
        } else {
            println!("[{}/{}] {what}", self.done, self.total);
        }
        let _ = std::io::stdout().flush();
    }
}

/// An exclusive lock held until dropped (or the process dies): one cell process per cell,
/// and one recording per data key, even across machines sharing the folder where the file
/// system supports locks.
fn lock(path: &Path) -> anyhow::Result<File> {
    let file = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(path)
        .with_context(|| format!("cannot open lock {}", path.display()))?;
    file.lock().with_context(|| format!("cannot lock {}", path.display()))?;
    Ok(file)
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
    let total = units(&opened.study, cell);
    run_steps(opened, cell, &mut Reporter { json: progress, nested: false, done: 0, total })?;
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
    let train_units = u64::from(study.train.epochs)
        * match study.train.stage {
            StudyStage::Steering => 1,
            StudyStage::Both => 2,
        };
    if read_json::<TrainDone>(&cell.train_done(dir)).is_some_and(|t| t.key == cell.train_key) {
        say.say(train_units, format!("{}: trained before", cell.condition()));
    } else {
        let (sessions, limit) = training_data(opened, cell, &data)?;
        train(study, cell, dir, &sessions, limit, say)?;
    }
    let track = Track::resolve(&study.track)?;
    for &judge in &study.train.judge {
        let done = cell.sweep_done(dir, judge);
        if read_json::<SweepDone>(&done).is_some_and(|s| s.key == cell.sweep_key) {
            say.say(
                cell.sweep_mph.len() as u64,
                format!("{}: {} swept before", cell.condition(), judge.name()),
            );
            continue;
        }
        let config = EvalConfig {
            track: track.clone(),
            laps: study.eval.laps,
            set_speed_mph: None,
            speed_cap_mph: 0.0,
        };
        let model = cell.model(dir, judge);
        let report = sweep(&model, &config, &cell.sweep_mph, |r| {
            if let Err(e) = history::record_eval(dir, r) {
                eprintln!(
                    "pitwall: cannot append to {}: {e}",
                    dir.join(history::HISTORY).display()
                );
            }
            let verdict = if r.verdict.pass { "pass" } else { "fail" };
            let mph = r.set_speed_mph.unwrap_or(r.speed_cap_mph);
            say.say(
                1,
                format!("{}: {} model at {mph:.0} mph: {verdict}", cell.condition(), judge.name()),
            );
        })?;
        let result = SweepDone { key: cell.sweep_key.clone(), judge, sweep: report };
        write_json(&done, &result)?;
    }
    if rides_along(study, cell) {
        ride_along(opened, cell)?;
        say.say(1, format!("{}: ride-along recorded", cell.condition()));
    }
    Ok(())
}

/// How much of the data a training amount limits each session to.
#[derive(Debug, Clone, Copy)]
enum Limit {
    Laps(u32),
    Frames(usize),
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
    let total = units(&opened.study, needed);
    run_steps(opened, needed, &mut Reporter { json: false, nested: true, done: 0, total })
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

/// The next DAgger round's data: this round's model drives while the scripted expert rides
/// along, labels every frame and takes over when the car strays.
fn ride_along(opened: &StudyFolder, cell: &Cell) -> anyhow::Result<()> {
    let (study, dir) = (&opened.study, &opened.dir);
    let (Amount::Dagger { round, .. }, Some(d)) = (cell.amount, &study.dagger) else {
        return Ok(());
    };
    let final_dir = cell.ride_along_dir(dir);
    if final_dir.join("recorded.json").exists() {
        return Ok(());
    }
    let partial = beside(&final_dir, "partial");
    if partial.exists() {
        std::fs::remove_dir_all(&partial)
            .with_context(|| format!("cannot remove {}", partial.display()))?;
    }
    let mut args = record_args(study, cell, d.ride_along_laps, &partial);
    // Each round's drive makes its own choices of line.
    args.drive.seed = cell.seed.wrapping_mul(1000).wrapping_add(u64::from(round) + 1);
    args.model = Some(cell.model(dir, study.train.judge[0]));
    args.beta = d.beta;
    args.takeover_offset = d.takeover_offset;
    let recorded = super::record_cmd::record_session(&args)?;
    super::sim_cmd::require_completed(&recorded.report, d.ride_along_laps)?;
    let done = Recorded {
        key: cell.train_key.clone(),
        laps: d.ride_along_laps,
        frames: recorded.status.frames,
    };
    write_json(&partial.join("recorded.json"), &done)?;
    std::fs::rename(&partial, &final_dir)?;
    history::record_session(dir, &final_dir)
        .with_context(|| format!("cannot append to {}", dir.join(history::HISTORY).display()))?;
    Ok(())
}

/// `DIR.suffix` beside `DIR` (not `with_extension`: a folder named for 27.5 mph has a dot).
fn beside(dir: &Path, suffix: &str) -> PathBuf {
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    dir.with_file_name(format!("{name}.{suffix}"))
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Option<T> {
    serde_json::from_slice(&std::fs::read(path).ok()?).ok()
}

fn write_json(path: &Path, value: &impl serde::Serialize) -> anyhow::Result<()> {
    crate::files::write_atomic(path, serde_json::to_string_pretty(value)?.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}

/// What a finished recording says of itself (`recorded.json` in its folder).
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Recorded {
    key: String,
    laps: u32,
    frames: u64,
}

/// The cell's recording, made (or made longer) when missing or too short.
fn ensure_recording(opened: &StudyFolder, cell: &Cell) -> anyhow::Result<PathBuf> {
    let final_dir = cell.data_dir(&opened.dir);
    let parent = final_dir.parent().unwrap_or(&opened.dir);
    std::fs::create_dir_all(parent)
        .with_context(|| format!("cannot create {}", parent.display()))?;
    let _lock = lock(&beside(&final_dir, "lock"))?;
    let enough = |r: &Recorded| {
        r.key == cell.data_key
            && r.laps >= cell.record_laps
            && match cell.amount {
                Amount::Frames(n) => r.frames >= n as u64,
                Amount::Laps(_) | Amount::Dagger { .. } | Amount::ExpertMatching { .. } => true,
            }
    };
    let existing = read_json::<Recorded>(&final_dir.join("recorded.json"));
    if existing.as_ref().is_some_and(enough) {
        return Ok(final_dir);
    }
    // The first laps of a longer drive are the laps a shorter one drove (the simulator and the
    // expert are deterministic), so a longer recording replaces a shorter one for every cell.
    let mut laps = cell.record_laps.max(existing.as_ref().map_or(0, |r| r.laps));
    let partial = beside(&final_dir, "partial");
    loop {
        if partial.exists() {
            std::fs::remove_dir_all(&partial)
                .with_context(|| format!("cannot remove {}", partial.display()))?;
        }
        let recorded =
            super::record_cmd::record_session(&record_args(&opened.study, cell, laps, &partial))?;
        super::sim_cmd::require_completed(&recorded.report, laps)?;
        let done = Recorded { key: cell.data_key.clone(), laps, frames: recorded.status.frames };
        if enough(&done) {
            write_json(&partial.join("recorded.json"), &done)?;
            break;
        }
        laps += 1;
    }
    if final_dir.exists() {
        let old = beside(&final_dir, "old");
        let _ = std::fs::remove_dir_all(&old);
        std::fs::rename(&final_dir, &old)?;
        std::fs::rename(&partial, &final_dir)?;
        let _ = std::fs::remove_dir_all(&old);
    } else {
        std::fs::rename(&partial, &final_dir)?;
    }
    history::record_session(&opened.dir, &final_dir).with_context(|| {
        format!("cannot append to {}", opened.dir.join(history::HISTORY).display())
    })?;
    Ok(final_dir)
}

fn record_args(study: &Study, cell: &Cell, laps: u32, out: &Path) -> RecordArgs {
    RecordArgs {
        drive: ExpertArgs {
            expert: true,
            track: study.track.clone(),
            laps,
            speed: Some(cell.speed_mph),
            race: false,
            max_speed: None,
            seed: cell.seed,
            line: match study.data.line {
                Line::Diverse => LineArg::Diverse,
                Line::Center => LineArg::Center,
                Line::Left => LineArg::Left,
                Line::Right => LineArg::Right,
            },
            realtime: false,
        },
        model: None,
        beta: 0.0,
        takeover_offset: 1.0,
        no_takeover: false,
        out: out.to_owned(),
        cameras: match study.data.cameras {
            Cameras::All => RecordCamerasArg::All,
            Cameras::Center => RecordCamerasArg::Center,
        },
        resume: false,
        workspace: None,
        no_history: true,
        json: false,
    }
}

fn train(
    study: &Study,
    cell: &Cell,
    dir: &Path,
    sessions: &[PathBuf],
    limit: Limit,
    say: &mut Reporter,
) -> anyhow::Result<()> {
    let t = &study.train;
    let best = cell.model(dir, Judge::Best);
    let checkpoint = crate::train::checkpoint::default_path(&best);
    let args = |resume: bool| TrainArgs {
        sessions: sessions.to_vec(),
        out: best.clone(),
        workspace: Some(dir.to_owned()),
        no_history: false,
        stage: match t.stage {
            StudyStage::Steering => StageArg::Steering,
            StudyStage::Both => StageArg::Both,
        },
        init: None,
        epochs: t.epochs,
        batch: t.batch,
        lr: t.lr,
        seed: cell.seed,
        side_correction: match study.data.cameras {
            Cameras::All => t.side_correction,
            Cameras::Center => 0.0,
        },
        smooth: (t.smooth_sigma > 0.0).then_some(t.smooth_sigma),
        val_fraction: t.val_fraction,
        no_augment: !t.augment,
        no_flip: !t.flip,
        laps: match limit {
            Limit::Laps(n) => Some(n),
            Limit::Frames(_) => None,
        },
        frames: match limit {
            Limit::Frames(n) => Some(n),
            Limit::Laps(_) => None,
        },
        last_epoch: Some(cell.model(dir, Judge::Last)),
        checkpoint: Some(checkpoint.clone()),
        resume,
        conv: super::ConvArg::Fast,
        json: false,
        verbose: true,
    };
    let condition = cell.condition();
    let mut on_epoch = |e: &crate::train::EpochReport| {
        say.say(1, format!("{condition}: {} epoch {}/{}", e.head.name(), e.epoch, t.epochs));
    };
    // A killed run goes on from its last epoch; a checkpoint that does not fit starts over.
    let report = if checkpoint.exists() {
        super::train_cmd::train_model(&args(true), &mut on_epoch).or_else(|e| {
            eprintln!("pitwall: starting the training over: {}", super::one_line(&e));
            super::train_cmd::train_model(&args(false), &mut on_epoch)
        })?
    } else {
        super::train_cmd::train_model(&args(false), &mut on_epoch)?
    };
    let frames = report.sessions.iter().map(|s| s.frames).sum();
    write_json(&cell.train_done(dir), &TrainDone { key: cell.train_key.clone(), frames, report })
}
