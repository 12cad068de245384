//! `pitwall study`: run a study (cells as processes, `--jobs` at a time), resume one, run one
//! cell, write the Slurm array job, and report.
//!
//! A study folder holds `study.toml` (the study as last run), `data/` (one recording per
//! track, training speed, line, cameras and seed), `cells/` (a folder per condition and seed:
//! models, `train.json`, one `sweep-*.json` per judged epoch), `logs/`, `history.jsonl` (every
//! session, training run and evaluation, for `pitwall history`) and the results.

use std::path::PathBuf;

use anyhow::{Context as _, bail};
use clap::{Args, Subcommand};

use crate::study::folder::STUDY_FILE;
use crate::study::report;
use crate::study::slurm::{SlurmOptions, script};
use crate::study::{Study, StudyFolder};

/// `pitwall study`
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct StudyArgs {
    /// Resume, run one cell, write a Slurm job, or report.
    #[command(subcommand)]
    pub command: Option<StudyCommand>,
    /// Run a study.
    #[command(flatten)]
    pub run: StudyRunArgs,
}

/// Which study: a file, a preset, or the one a study folder already holds.
#[derive(Debug, Args)]
pub struct StudySource {
    /// The study file (see tests/fixtures/tiny-study.toml); without it and --preset, the
    /// study already in --out.
    pub file: Option<PathBuf>,
    /// A built-in study: table3, table4, table4-realistic, insight2 or dagger.
    #[arg(long, conflicts_with = "file")]
    pub preset: Option<String>,
    /// The study folder (created; an existing one resumes, redoing only what changed).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `pitwall study FILE|--preset NAME --out DIR`
#[derive(Debug, Args)]
pub struct StudyRunArgs {
    /// The study.
    #[command(flatten)]
    pub source: StudySource,
    /// Cells run at once, as separate processes sharing the cores.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Print progress and the results as JSON lines instead of progress bars.
    #[arg(long)]
    pub json: bool,
}

/// `pitwall study ...`
#[derive(Debug, Subcommand)]
pub enum StudyCommand {
    /// Run one cell of a study folder: record (when its data is missing), train, sweep.
    Cell {
        /// The study folder.
        dir: PathBuf,
        /// The cell's index (a Slurm array task id).
        id: usize,
        /// Report progress as JSON lines on stdout, and stop when stdin closes (the way
        /// `pitwall study` runs its cells).
        #[arg(long)]
        progress: bool,
    },
    /// Write a Slurm array job (on stdout) that runs every cell of the study into --out.
    Slurm {
        /// The study.
        #[command(flatten)]
        source: StudySource,
        /// Cores per task.
        #[arg(long, default_value_t = 2)]
        cpus_per_task: u32,
        /// Memory per task (for example 8G).
        #[arg(long)]
        mem: Option<String>,
        /// Time limit per task (for example 02:00:00).
        #[arg(long)]
        time: Option<String>,
        /// Partition.
        #[arg(long)]
        partition: Option<String>,
        /// At most this many tasks at once.
        #[arg(long)]
        max_running: Option<u32>,
    },
    /// Write results.md, results.csv and results.json from the finished cells of a study
    /// folder (local or Slurm), and print the tables.
    Report {
        /// The study folder.
        dir: PathBuf,
    },
}

/// Writes the study `source` names into its folder (keeping the one there when none is
/// named) and opens it.
fn prepare(source: &StudySource) -> anyhow::Result<StudyFolder> {
    let Some(dir) = &source.out else {
        bail!("give the study folder with --out DIR");
    };
    let text = match (&source.file, &source.preset) {
        (Some(file), _) => {
            let study = Study::load(file)?;
            Some(toml::to_string(&study)?)
        }
        (None, Some(name)) => Some(toml::to_string(&Study::preset(name)?)?),
        (None, None) => None,
    };
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let dir = std::fs::canonicalize(dir)?;
    match text {
        Some(text) => {
            let header = "# The study as last run by pitwall; edit it and run `pitwall study --out \
                          DIR` again to redo only the cells a change touches.\n";
            crate::files::write_atomic(&dir.join(STUDY_FILE), format!("{header}{text}").as_bytes())
                .with_context(|| format!("cannot write {}", dir.join(STUDY_FILE).display()))?;
        }
        None if !dir.join(STUDY_FILE).exists() => {
            bail!("give a study file or --preset NAME ({} holds no study yet)", dir.display());
        }
        None => {}
    }
    StudyFolder::open(&dir)
}

pub(super) fn study(args: &StudyArgs) -> anyhow::Result<()> {
    match &args.command {
        None => {
            let opened = prepare(&args.run.source)?;
            if args.run.jobs == 0 {
                bail!("--jobs must be at least 1");
            }
            super::study_run::run_all(&opened, args.run.jobs, args.run.json)?;
            let results = opened.write_report()?;
            if args.run.json {
                let rows = report::rows(&opened.study, &results);
                println!("{}", serde_json::json!({"event": "results", "conditions": rows}));
            } else {
                eprintln!("results in {}", opened.dir.join("results.md").display());
            }
            let unfinished = results.iter().filter(|r| !r.finished(&opened.study.train.judge));
            match unfinished.count() {
                0 => Ok(()),
                n => bail!(
                    "{n} cells did not finish; their logs are in {}",
                    opened.dir.join("logs").display()
                ),
            }
        }
        Some(StudyCommand::Cell { dir, id, progress }) => {
            let opened = StudyFolder::open(dir)?;
            let Some(cell) = opened.cells.get(*id) else {
                bail!(
                    "{} has cells 0 to {}; there is no cell {id}",
                    dir.display(),
                    opened.cells.len() - 1
                );
            };
            super::study_cell::run_cell(&opened, cell, *progress)
        }
        Some(StudyCommand::Slurm { source, cpus_per_task, mem, time, partition, max_running }) => {
            let opened = prepare(source)?;
            std::fs::create_dir_all(opened.dir.join("logs"))?;
            let exe = std::env::current_exe().context("cannot find the pitwall binary")?;
            let options = SlurmOptions {
                cpus_per_task: *cpus_per_task,
                mem: mem.clone(),
                time: time.clone(),
                partition: partition.clone(),
                max_running: *max_running,
            };
            print!(
                "{}",
                script(&opened.study.name, &opened.dir, &exe, opened.cells.len(), &options)
            );
            Ok(())
        }
        Some(StudyCommand::Report { dir }) => {
            let opened = StudyFolder::open(dir)?;
            let results = opened.write_report()?;
            let rows = report::rows(&opened.study, &results);
            let done = results.iter().filter(|r| r.finished(&opened.study.train.judge)).count();
            print!("{}", report::markdown(&opened.study, &rows, done, results.len()));
            Ok(())
        }
    }
}
