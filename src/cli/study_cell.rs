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
    1 + u64::from(study.train.epochs) * stages
        + (study.train.judge.len() * cell.sweep_mph.len()) as u64
}

struct Reporter {
    json: bool,
    done: u64,
    total: u64,
}

impl Reporter {
    fn say(&mut self, add: u64, what: String) {
        self.done = (self.done + add).min(self.total);
        if self.json {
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
    let (dir, study) = (&opened.dir, &opened.study);
    let cell_dir = cell.dir(dir);
    std::fs::create_dir_all(&cell_dir)
        .with_context(|| format!("cannot create {}", cell_dir.display()))?;
    let _cell_lock = lock(&cell_dir.join(".lock"))?;
    let mut say = Reporter { json: progress, done: 0, total: units(study, cell) };
    let data = ensure_recording(opened, cell)?;
    say.say(1, format!("{}: data recorded", cell.condition()));
    let train_units =
        units(study, cell) - 1 - (study.train.judge.len() * cell.sweep_mph.len()) as u64;
    match read_json::<TrainDone>(&cell.train_done(dir)).filter(|t| t.key == cell.train_key) {
        Some(_) => say.say(train_units, format!("{}: trained before", cell.condition())),
        None => train(study, cell, dir, &data, &mut say)?,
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
    if progress {
        println!("{}", serde_json::to_string(&CellProgress::Finished)?);
    }
    Ok(())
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
    let _lock = lock(&final_dir.with_extension("lock"))?;
    let enough = |r: &Recorded| {
        r.key == cell.data_key
            && r.laps >= cell.record_laps
            && match cell.amount {
                Amount::Laps(_) => true,
                Amount::Frames(n) => r.frames >= n as u64,
            }
    };
    let existing = read_json::<Recorded>(&final_dir.join("recorded.json"));
    if existing.as_ref().is_some_and(enough) {
        return Ok(final_dir);
    }
    // The first laps of a longer drive are the laps a shorter one drove (the simulator and the
    // expert are deterministic), so a longer recording replaces a shorter one for every cell.
    let mut laps = cell.record_laps.max(existing.as_ref().map_or(0, |r| r.laps));
    let partial = final_dir.with_extension("partial");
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
        let old = final_dir.with_extension("old");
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
    data: &Path,
    say: &mut Reporter,
) -> anyhow::Result<()> {
    let t = &study.train;
    let best = cell.model(dir, Judge::Best);
    let checkpoint = crate::train::checkpoint::default_path(&best);
    let args = |resume: bool| TrainArgs {
        sessions: vec![data.to_owned()],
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
        laps: match cell.amount {
            Amount::Laps(n) => Some(n),
            Amount::Frames(_) => None,
        },
        frames: match cell.amount {
            Amount::Frames(n) => Some(n),
            Amount::Laps(_) => None,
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
