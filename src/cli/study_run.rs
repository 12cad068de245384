//! Running a study's cells on this machine: `--jobs` cell processes at a time, the cores split
//! between them, a progress bar per running cell and one for the whole study (or JSON lines).
//!
//! Each cell is its own `pitwall study cell DIR ID --progress` process: its stdout carries
//! [`CellProgress`] lines, its stderr goes to `logs/cell-ID.log`, and its stdin is a pipe that
//! this process holds, so a cell whose runner dies (killed, even) stops instead of racing the
//! next run.

use std::collections::VecDeque;
use std::io::BufRead as _;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use anyhow::Context as _;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::study_cell::{CellProgress, units};
use crate::study::StudyFolder;
use crate::study::report::CellResult;
use crate::threads::{THREADS_VAR, cores};

enum Event {
    Line(usize, String),
    Closed(usize),
}

struct Running {
    id: usize,
    child: Child,
    /// Held open: the cell exits when it closes.
    _stdin: Option<ChildStdin>,
    bar: ProgressBar,
    done: u64,
    recorded: bool,
}

/// One JSON line of `pitwall study --json`.
fn emit(json: bool, value: &serde_json::Value) {
    if json {
        println!("{value}");
    }
}

fn bar_style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template)
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ")
}

/// Runs every unfinished cell, `jobs` at a time; failures are logged and counted, not fatal.
pub(super) fn run_all(opened: &StudyFolder, jobs: usize, json: bool) -> anyhow::Result<()> {
    let (study, dir) = (&opened.study, &opened.dir);
    let judges = &study.train.judge;
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("cannot create {}", logs.display()))?;
    let cores = cores();
    let jobs = jobs.min(cores).max(1);
    let threads = (cores / jobs).max(1);
    let total: u64 = opened.cells.iter().map(|c| units(study, c)).sum();
    let mut pending: VecDeque<usize> = VecDeque::new();
    let mut finished_units = 0;
    for cell in &opened.cells {
        if CellResult::load(dir, cell, judges).finished(judges) {
            finished_units += units(study, cell);
        } else {
            pending.push_back(cell.id);
        }
    }
    let multi = MultiProgress::with_draw_target(if json {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    });
    let overall = multi.add(ProgressBar::new(total));
    overall.set_style(bar_style(
        "{prefix:>12} [{bar:40}] {percent:>3}%  {elapsed_precise} elapsed, {eta_precise} left  {msg}",
    ));
    overall.set_prefix(study.name.clone());
    overall.set_position(finished_units);
    overall.reset_eta();
    overall.set_message(format!(
        "{} of {} cells to run, {jobs} at a time",
        pending.len(),
        opened.cells.len()
    ));
    overall.enable_steady_tick(Duration::from_millis(500));
    emit(
        json,
        &serde_json::json!({"event": "study", "name": study.name, "cells": opened.cells.len(),
            "to_run": pending.len(), "jobs": jobs, "threads_per_job": threads}),
    );
    let (tx, rx) = mpsc::channel();
    let mut running: Vec<Running> = Vec::new();
    let launcher = Launcher { opened, exe: std::env::current_exe()?, threads, multi: &multi, json };
    while !pending.is_empty() || !running.is_empty() {
        while running.len() < jobs && !pending.is_empty() {
            // A cell whose recording another running cell is still making would only wait for
            // it: start one with other data first when there is one.
            let busy = |id: usize| {
                running.iter().any(|r| {
                    !r.recorded && opened.cells[r.id].data_key == opened.cells[id].data_key
                })
            };
            let at = pending.iter().position(|&id| !busy(id)).unwrap_or(0);
            let Some(id) = pending.remove(at) else { break };
            running.push(launcher.start(id, tx.clone())?);
        }
        let Ok(event) = rx.recv() else { break };
        match event {
            Event::Line(id, line) => {
                if let Some(r) = running.iter_mut().find(|r| r.id == id) {
                    launcher.progress(r, &line, &overall);
                }
            }
            Event::Closed(id) => {
                if let Some(at) = running.iter().position(|r| r.id == id) {
                    launcher.finish(running.swap_remove(at), &overall)?;
                }
            }
        }
    }
    overall.finish_and_clear();
    Ok(())
}

/// Starts cell processes and follows them.
struct Launcher<'a> {
    opened: &'a StudyFolder,
    exe: std::path::PathBuf,
    threads: usize,
    multi: &'a MultiProgress,
    json: bool,
}

impl Launcher<'_> {
    fn log(&self, id: usize) -> std::path::PathBuf {
        self.opened.dir.join("logs").join(format!("cell-{id}.log"))
    }

    fn start(&self, id: usize, tx: mpsc::Sender<Event>) -> anyhow::Result<Running> {
        let (study, cell) = (&self.opened.study, &self.opened.cells[id]);
        let log = std::fs::File::create(self.log(id))
            .with_context(|| format!("cannot create {}", self.log(id).display()))?;
        let mut child = Command::new(&self.exe)
            .args(["study", "cell"])
            .arg(&self.opened.dir)
            .arg(id.to_string())
            .arg("--progress")
            .env(THREADS_VAR, self.threads.to_string())
            .env("RAYON_NUM_THREADS", self.threads.to_string())
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(log)
            .spawn()
            .context("cannot start a cell process")?;
        let stdout = child.stdout.take();
        std::thread::Builder::new().name(format!("cell-{id}-out")).spawn(move || {
            if let Some(out) = stdout {
                for line in std::io::BufReader::new(out).lines().map_while(Result::ok) {
                    let _ = tx.send(Event::Line(id, line));
                }
            }
            let _ = tx.send(Event::Closed(id));
        })?;
        let bar = self.multi.add(ProgressBar::new(units(study, cell)));
        bar.set_style(bar_style("{prefix:>12} [{bar:40}] {pos}/{len}  {msg}"));
        bar.set_prefix(format!("cell {id}"));
        bar.set_message(format!("{} seed {}", cell.condition(), cell.seed));
        emit(
            self.json,
            &serde_json::json!({"event": "cell_started", "cell": id,
                "condition": cell.condition(), "seed": cell.seed}),
        );
        let stdin = child.stdin.take();
        Ok(Running { id, child, _stdin: stdin, bar, done: 0, recorded: false })
    }

    fn progress(&self, r: &mut Running, line: &str, overall: &ProgressBar) {
        if let Ok(CellProgress::Step { done, total, what }) = serde_json::from_str(line) {
            overall.inc(done.saturating_sub(r.done));
            r.done = done;
            r.recorded = true;
            r.bar.set_position(done);
            r.bar.set_message(what.clone());
            emit(
                self.json,
                &serde_json::json!({"event": "step", "cell": r.id, "done": done,
                    "total": total, "what": what}),
            );
        }
    }

    fn finish(&self, mut r: Running, overall: &ProgressBar) -> anyhow::Result<()> {
        let status = r.child.wait()?;
        let cell = &self.opened.cells[r.id];
        let id = r.id;
        r.bar.finish_and_clear();
        if status.success() {
            overall.inc(units(&self.opened.study, cell).saturating_sub(r.done));
            let _ = self.multi.println(format!(
                "cell {id} ({} seed {}) finished",
                cell.condition(),
                cell.seed
            ));
            emit(self.json, &serde_json::json!({"event": "cell_finished", "cell": id}));
        } else {
            let log = self.log(id);
            let _ = self.multi.println(format!(
                "cell {id} ({} seed {}) failed ({status}); see {}",
                cell.condition(),
                cell.seed,
                log.display()
            ));
            emit(
                self.json,
                &serde_json::json!({"event": "cell_failed", "cell": id,
                    "status": status.to_string(), "log": log}),
            );
        }
        Ok(())
    }
}
