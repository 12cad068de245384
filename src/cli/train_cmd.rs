//! `pitwall train`: headless training with a progress line on a terminal.

use std::io::IsTerminal as _;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::{Context as _, bail};

use super::{StageArg, TrainArgs};
use crate::model::Model;
use crate::model::preprocess::PreprocessSpec;
use crate::recording::Session;
use crate::train::dataset::Limit;
use crate::train::{Augment, Dataset, DatasetConfig, Stage, TrainConfig, TrainEvent, train as run};

pub(super) fn train(args: &TrainArgs) -> anyhow::Result<()> {
    let report = train_model(args, |_| {})?;
    print_summary(args, &report);
    Ok(())
}

/// Trains as `args` say, writes the model (and the final epoch's, when asked) and appends the
/// run to the history (unless told not to); prints nothing on stdout. `on_epoch` hears each
/// epoch as it ends. The study's cells train through this too.
pub(super) fn train_model(
    args: &TrainArgs,
    mut on_epoch: impl FnMut(&crate::train::EpochReport),
) -> anyhow::Result<crate::train::TrainReport> {
    if args.epochs == 0 || args.batch == 0 {
        bail!("--epochs and --batch must be at least 1");
    }
    if !(args.lr > 0.0 && args.lr.is_finite()) {
        bail!("--lr {} must be a positive number", args.lr);
    }
    if !(0.0..1.0).contains(&args.val_fraction) {
        bail!("--val-fraction {} must be in 0..1", args.val_fraction);
    }
    let init = match &args.init {
        Some(path) => Some(Model::load(path)?),
        None if args.stage == StageArg::Throttle => {
            bail!(
                "--stage throttle trains on the frozen backbone of a trained model: give --init FILE"
            )
        }
        None => None,
    };
    let sessions = args.sessions.iter().map(Session::open).collect::<Result<Vec<_>, _>>()?;
    let spec = init.as_ref().map_or_else(PreprocessSpec::default, |m| m.meta.preprocess);
    let config = DatasetConfig {
        side_cameras: args.side_correction != 0.0,
        side_correction: args.side_correction,
        smooth_sigma: args.smooth,
        val_fraction: args.val_fraction,
        seed: args.seed,
        limit: match (args.laps, args.frames) {
            (Some(0), _) | (_, Some(0)) => bail!("--laps and --frames must be at least 1"),
            (Some(n), _) => Some(Limit::Laps(n)),
            (None, Some(n)) => Some(Limit::Frames(n)),
            (None, None) => None,
        },
        ..DatasetConfig::default()
    };
    let loading = Instant::now();
    let data = Dataset::build(&sessions, &config, spec);
    let tty = std::io::stderr().is_terminal();
    let talk = tty || args.verbose;
    if talk {
        eprintln!(
            "pitwall: {} training and {} validation samples decoded in {:.1} s",
            data.train.len(),
            data.val.len(),
            loading.elapsed().as_secs_f64()
        );
    }
    for skipped in data.skipped.iter().take(5) {
        eprintln!("pitwall: skipped {skipped}");
    }
    if data.train.is_empty() {
        bail!("no usable frames in {} session(s)", sessions.len());
    }
    let train_config = train_config(args);
    create_folders(&args.out, train_config.checkpoint.as_deref())?;
    create_folders(&args.out, args.last_epoch.as_deref())?;
    if let Some(path) = &train_config.checkpoint {
        if args.resume {
            eprintln!("pitwall: resuming from {}", path.display());
        } else if path.exists() {
            eprintln!(
                "pitwall: starting over; {} holds an unfinished run (--resume goes on from it)",
                path.display()
            );
        }
    }
    let started = Instant::now();
    let (model, report) = run(init.as_ref(), &data, &train_config, &AtomicBool::new(false), |e| {
        match e {
            TrainEvent::Batch { head, epoch, batch, batches, loss } if tty => {
                eprint!(
                    "\r{} epoch {epoch}/{} batch {batch}/{batches} loss {loss:.5}   ",
                    head.name(),
                    args.epochs
                );
            }
            TrainEvent::Epoch(e) => {
                on_epoch(&e);
                if !talk {
                    return;
                }
                let val = e.val_loss.map_or_else(|| "-".to_owned(), |v| format!("{v:.5}"));
                eprintln!(
                    "\r{} epoch {}/{}: train {:.5}, validation {val}{}, {:.0} samples/s, {:.0} s elapsed",
                    e.head.name(),
                    e.epoch,
                    args.epochs,
                    e.train_loss,
                    if e.best { " (best)" } else { "" },
                    e.samples_per_s,
                    started.elapsed().as_secs_f64()
                );
            }
            TrainEvent::Batch { .. } | TrainEvent::StageStarted { .. } => {}
        }
    })?;
    model.save(&args.out)?;
    if !args.no_history {
        record_in_history(args, &sessions, &report)?;
    }
    Ok(report)
}

/// The model and its checkpoint may go to a folder that does not exist yet (models/).
fn create_folders(out: &Path, checkpoint: Option<&Path>) -> anyhow::Result<()> {
    for file in std::iter::once(out).chain(checkpoint) {
        if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| {
                format!("cannot create {} for {}", dir.display(), file.display())
            })?;
        }
    }
    Ok(())
}

fn record_in_history(
    args: &TrainArgs,
    sessions: &[Session],
    report: &crate::train::TrainReport,
) -> anyhow::Result<()> {
    let workspace = super::workspace_of(args.workspace.as_deref(), &args.sessions[0]);
    let laps = match (args.laps, args.frames) {
        (Some(n), _) => sessions
            .iter()
            .map(|s| {
                let driven = crate::recording::stats::SessionStats::of(s).laps_driven?;
                Some(driven.min(n))
            })
            .sum(),
        // Part of a lap is not a lap count.
        (None, Some(_)) => None,
        (None, None) => crate::eval::history::laps_of(sessions),
    };
    // The final epoch's model is a model of the same run and data.
    for model in std::iter::once(&args.out).chain(&args.last_epoch) {
        crate::eval::history::record_training(&workspace, model, laps, report).with_context(
            || {
                format!(
                    "cannot append to {}",
                    workspace.join(crate::eval::history::HISTORY).display()
                )
            },
        )?;
    }
    Ok(())
}

fn train_config(args: &TrainArgs) -> TrainConfig {
    let augment = if args.no_augment {
        Augment::OFF
    } else {
        Augment { flip: !args.no_flip, ..Augment::default() }
    };
    TrainConfig {
        stage: match args.stage {
            StageArg::Steering => Stage::Steering,
            StageArg::Throttle => Stage::Throttle,
            StageArg::Both => Stage::Both,
        },
        epochs: args.epochs,
        batch: args.batch,
        lr: args.lr,
        seed: args.seed,
        augment,
        checkpoint: Some(
            args.checkpoint
                .clone()
                .unwrap_or_else(|| crate::train::checkpoint::default_path(&args.out)),
        ),
        resume: args.resume,
        last_epoch: args.last_epoch.clone(),
        conv: match args.conv {
            super::ConvArg::Fast => crate::model::pilotnet::ConvImpl::Fast,
            super::ConvArg::Stock => crate::model::pilotnet::ConvImpl::Stock,
        },
    }
}

fn print_summary(args: &TrainArgs, report: &crate::train::TrainReport) {
    if args.json {
        println!("{}", serde_json::json!({ "out": args.out, "report": report }));
    } else {
        for s in &report.stages {
            let baseline = s
                .baseline_val_loss
                .map_or_else(String::new, |b| format!(" (predicting the mean: {b:.5})"));
            println!(
                "{}: best epoch {} of {}, loss {:.5}{baseline}",
                s.head.name(),
                s.best_epoch,
                s.epochs.len(),
                s.best_loss
            );
        }
        println!("wrote {}", args.out.display());
    }
}
