//! The steps of a study's cell, each ending by renaming its result into place: the recording
//! (made once per data key, or made longer), the training, a sweep per judged epoch (resumed
//! speed by speed) and a DAgger round's ride-along; and the progress lines a cell prints.

use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context as _;

use super::{ExpertArgs, LineArg, RecordArgs, RecordCamerasArg, StageArg, TrainArgs};
use crate::eval::{EvalConfig, EvalReport, SweepReport, history, max_stable_speed, sweep};
use crate::files::read_json;
use crate::study::plan::Amount;
use crate::study::report::{SweepDone, TrainDone};
use crate::study::spec::{Cameras, Judge, Line, StudyStage};
use crate::study::{Cell, Study, StudyFolder};
use crate::train::dataset::Limit;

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

/// Where a cell's progress goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Audience {
    /// `pitwall study`, reading [`CellProgress`] lines on stdout.
    Runner,
    /// A person or a Slurm output file: plain lines on stdout.
    Person,
    /// Another cell that runs this one on its behalf: plain lines on stderr, so its runner
    /// hears only about its own cell.
    Nested,
}

/// A cell's progress, in its units of work.
pub(super) struct Reporter {
    audience: Audience,
    done: u64,
    total: u64,
}

impl Reporter {
    /// Nothing done yet of `total` units.
    pub(super) fn new(audience: Audience, total: u64) -> Self {
        Self { audience, done: 0, total }
    }

    pub(super) fn say(&mut self, add: u64, what: String) {
        self.done = (self.done + add).min(self.total);
        match self.audience {
            Audience::Runner => {
                let line = CellProgress::Step { done: self.done, total: self.total, what };
                println!("{}", serde_json::to_string(&line).unwrap_or_default());
            }
            Audience::Person => println!("[{}/{}] {what}", self.done, self.total),
            Audience::Nested => eprintln!("[{}/{}] {what}", self.done, self.total),
        }
        let _ = std::io::stdout().flush();
    }
}

/// An exclusive lock held until dropped (or the process dies): one cell process per cell,
/// and one recording per data key, even across machines sharing the folder where the file
/// system supports locks.
pub(super) fn lock(path: &Path) -> anyhow::Result<File> {
    let file = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(path)
        .with_context(|| format!("cannot open lock {}", path.display()))?;
    file.lock().with_context(|| format!("cannot lock {}", path.display()))?;
    Ok(file)
}

/// Sweeps the model that kept `judge`'s epoch, speed by speed: each speed's run is appended
/// to a partial file as it ends, so a killed sweep goes on at the next speed (each run is
/// deterministic, so the result is the one an uninterrupted sweep gives).
pub(super) fn sweep_judged(
    opened: &StudyFolder,
    cell: &Cell,
    judge: Judge,
    say: &mut Reporter,
) -> anyhow::Result<()> {
    let (dir, study) = (&opened.dir, &opened.study);
    let done = cell.sweep_done(dir, judge);
    if read_json::<SweepDone>(&done).is_some_and(|s| s.key == cell.sweep_key) {
        let n = cell.sweep_mph.len() as u64;
        say.say(n, format!("{}: {} swept before", cell.condition(), judge.name()));
        return Ok(());
    }
    let partial = beside(&done, "partial");
    // Whole lines only: a torn last line is a run to do again.
    let mut rows: Vec<EvalReport> = std::fs::read_to_string(&partial)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    let ran = |rows: &[EvalReport], mph: f64| rows.iter().any(|r| r.set_speed_mph == Some(mph));
    let todo: Vec<f64> = cell.sweep_mph.iter().copied().filter(|s| !ran(&rows, *s)).collect();
    say.say(
        cell.sweep_mph.len() as u64 - todo.len() as u64,
        format!("{}: {} sweep resumed", cell.condition(), judge.name()),
    );
    let config = EvalConfig {
        track: super::sim_cmd::track_in(
            &study.track,
            study.world.as_deref(),
            study_world_seed(study, cell),
        )?,
        laps: study.eval.laps,
        set_speed_mph: None,
        speed_cap_mph: 0.0,
    };
    let mut failed_write = None;
    let jobs = crate::threads::cores();
    let report = sweep(&cell.model(dir, judge), &config, &todo, jobs, |r| {
        if let Err(e) = append_line(&partial, r) {
            failed_write.get_or_insert(e);
        }
        if let Err(e) = history::record_eval(dir, r) {
            eprintln!("pitwall: cannot append to {}: {e}", dir.join(history::HISTORY).display());
        }
        let verdict = if r.verdict.pass { "pass" } else { "fail" };
        let mph = r.set_speed_mph.unwrap_or(r.speed_cap_mph);
        say.say(
            1,
            format!("{}: {} model at {mph:.0} mph: {verdict}", cell.condition(), judge.name()),
        );
    })?;
    if let Some(e) = failed_write {
        return Err(e);
    }
    rows.extend(report.rows);
    // In the sweep's own order, whatever order the runs were made in.
    let order = |r: &EvalReport| cell.sweep_mph.iter().position(|s| r.set_speed_mph == Some(*s));
    rows.retain(|r| order(r).is_some());
    rows.sort_by_key(order);
    let max_stable_speed_mph = max_stable_speed(
        rows.iter().map(|r| (r.set_speed_mph.unwrap_or(r.speed_cap_mph), r.verdict.pass)),
    );
    let sweep = SweepReport { rows, max_stable_speed_mph };
    write_json(&done, &SweepDone { key: cell.sweep_key.clone(), judge, sweep })?;
    let _ = std::fs::remove_file(&partial);
    Ok(())
}

/// Appends one JSON line and syncs it.
fn append_line(path: &Path, value: &impl serde::Serialize) -> anyhow::Result<()> {
    let mut line = serde_json::to_string(value)?;
    line.push('\n');
    let mut file = File::options()
        .create(true)
        .append(true)
        .open(path)
        .with_context(|| format!("cannot open {}", path.display()))?;
    file.write_all(line.as_bytes())
        .and_then(|()| file.sync_data())
        .with_context(|| format!("cannot write {}", path.display()))
}

/// The next DAgger round's data: this round's model drives while the scripted expert rides
/// along, labels every frame and takes over when the car strays.
pub(super) fn ride_along(opened: &StudyFolder, cell: &Cell) -> anyhow::Result<()> {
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
pub(super) fn beside(dir: &Path, suffix: &str) -> PathBuf {
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    dir.with_file_name(format!("{name}.{suffix}"))
}

pub(super) fn write_json(path: &Path, value: &impl serde::Serialize) -> anyhow::Result<()> {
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
pub(super) fn ensure_recording(opened: &StudyFolder, cell: &Cell) -> anyhow::Result<PathBuf> {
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

/// A study's randomised world without a seed of its own draws from the cell's seed, so that a
/// study reruns exactly.
fn study_world_seed(study: &Study, cell: &Cell) -> Option<u64> {
    let world = study.world.as_deref().and_then(|w| crate::sim::world::World::choose(w).ok())?;
    (world.seed.is_none() && world.randomise != crate::sim::world::Randomise::Off)
        .then_some(cell.seed)
}

pub(super) fn record_args(study: &Study, cell: &Cell, laps: u32, out: &Path) -> RecordArgs {
    RecordArgs {
        drive: ExpertArgs {
            expert: true,
            track: study.track.clone(),
            world: study.world.clone(),
            world_seed: study_world_seed(study, cell),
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
        practice_failures: None,
        practice_past: crate::sim::practice::STRETCH_PAST_M,
        practice_frames: None,
        out: out.to_owned(),
        format: super::args::RecordFormat::Session,
        sync: super::args::SyncArgs::default(),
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

pub(super) fn train(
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
            eprintln!("pitwall: starting the training over: {}", crate::errors::one_line(&e));
            super::train_cmd::train_model(&args(false), &mut on_epoch)
        })?
    } else {
        super::train_cmd::train_model(&args(false), &mut on_epoch)?
    };
    let frames = report.sessions.iter().map(|s| s.frames).sum();
    write_json(&cell.train_done(dir), &TrainDone { key: cell.train_key.clone(), frames, report })
}
