//! `pitwall train`: headless training with a progress line on a terminal.

use std::io::IsTerminal as _;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::bail;

use super::{StageArg, TrainArgs};
use crate::jobs::training::{self, Progress, TrainJob};
use crate::train::dataset::Limit;
use crate::train::{Augment, DatasetConfig, Stage, TrainConfig, TrainEvent};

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
    mut on_epoch: impl FnMut(&crate::train::EpochReport) + Send,
) -> anyhow::Result<crate::train::TrainReport> {
    let job = job_of(args)?;
    let tty = std::io::stderr().is_terminal();
    let talk = tty || args.verbose;
    if let Some(path) = &job.train.checkpoint {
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
    training::run(&job, &AtomicBool::new(false), |progress| match progress {
        Progress::Loaded { train, val, skipped, seconds } => {
            if talk {
                eprintln!(
                    "pitwall: {train} training and {val} validation samples decoded in {seconds:.1} s"
                );
            }
            for skipped in skipped.iter().take(5) {
                eprintln!("pitwall: skipped {skipped}");
            }
        }
        Progress::Trainer(TrainEvent::Batch { head, epoch, batch, batches, loss }) if tty => {
            eprint!(
                "\r{} epoch {epoch}/{} batch {batch}/{batches} loss {loss:.5}   ",
                head.name(),
                args.epochs
            );
        }
        Progress::Trainer(TrainEvent::Epoch(e)) => {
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
        Progress::Trainer(TrainEvent::Batch { .. } | TrainEvent::StageStarted { .. }) => {}
    })
}

/// The run `args` describe, checked.
fn job_of(args: &TrainArgs) -> anyhow::Result<TrainJob> {
    if args.epochs == 0 || args.batch == 0 {
        bail!("--epochs and --batch must be at least 1");
    }
    if !(args.lr > 0.0 && args.lr.is_finite()) {
        bail!("--lr {} must be a positive number", args.lr);
    }
    if !(0.0..1.0).contains(&args.val_fraction) {
        bail!("--val-fraction {} must be in 0..1", args.val_fraction);
    }
    if args.init.is_none() && args.stage == StageArg::Throttle {
        bail!(
            "--stage throttle trains on the frozen backbone of a trained model: give --init FILE"
        );
    }
    let dataset = DatasetConfig {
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
    Ok(TrainJob {
        sessions: args.sessions.clone(),
        init: args.init.clone(),
        dataset,
        train: train_config(args),
        out: args.out.clone(),
        history: (!args.no_history)
            .then(|| super::workspace_of(args.workspace.as_deref(), &args.sessions[0])),
    })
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
