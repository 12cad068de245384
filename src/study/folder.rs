//! A study folder: `study.toml` (the study as last run) and the plan it expands to.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};

use super::report::{self, CellResult};
use super::{Cell, Study, cells};
use crate::sim::track::Track;

/// The study file as a study folder keeps it.
pub const STUDY_FILE: &str = "study.toml";

/// An opened study folder.
#[derive(Debug, Clone)]
pub struct StudyFolder {
    /// The folder.
    pub dir: PathBuf,
    /// Its study.
    pub study: Study,
    /// The study's cells.
    pub cells: Vec<Cell>,
}

impl StudyFolder {
    /// Reads the study a folder holds and plans its cells.
    pub fn open(dir: &Path) -> anyhow::Result<Self> {
        let file = dir.join(STUDY_FILE);
        if !file.exists() {
            bail!("{} is not a study folder (it has no {STUDY_FILE})", dir.display());
        }
        let study = Study::load(&file)?;
        let track = Track::resolve(&study.track)
            .with_context(|| format!("study file {}: `track`", file.display()))?;
        if let Some(world) = &study.world {
            crate::sim::world::World::choose(world)
                .with_context(|| format!("study file {}: `world`", file.display()))?;
        }
        let cells = cells(&study, track.length());
        Ok(Self { dir: dir.to_owned(), study, cells })
    }

    /// What every cell has finished, in plan order.
    pub fn results(&self) -> Vec<CellResult> {
        let judges = &self.study.train.judge;
        self.cells.iter().map(|c| CellResult::load(&self.dir, c, judges)).collect()
    }

    /// Reads every cell and writes `results.md`, `results.csv` and `results.json`.
    pub fn write_report(&self) -> anyhow::Result<Vec<CellResult>> {
        let results = self.results();
        let rows = report::rows(&self.study, &results);
        let done = results.iter().filter(|r| r.finished(&self.study.train.judge)).count();
        let write = |name: &str, bytes: &[u8]| {
            let path = self.dir.join(name);
            crate::files::write_atomic(&path, bytes)
                .with_context(|| format!("cannot write {}", path.display()))
        };
        let plots = self.dir.join("plots");
        std::fs::create_dir_all(&plots)
            .with_context(|| format!("cannot create {}", plots.display()))?;
        let mut md = report::markdown(&self.study, &rows, done, results.len());
        md.push_str("## Plots\n\n");
        for (stem, figure) in super::plots::figures(&self.study, &results, &rows) {
            for ext in ["svg", "png"] {
                crate::plot::write(
                    std::slice::from_ref(&figure),
                    &plots.join(format!("{stem}.{ext}")),
                )?;
            }
            let _ = write!(md, "![{}](plots/{stem}.svg)\n\n", figure.title);
        }
        write("results.md", md.as_bytes())?;
        let mut csv = csv::Writer::from_writer(Vec::new());
        for row in report::csv_rows(&results) {
            csv.serialize(row)?;
        }
        write("results.csv", &csv.into_inner()?)?;
        let json = serde_json::json!({ "study": self.study, "conditions": rows, "cells": results });
        write("results.json", serde_json::to_string_pretty(&json)?.as_bytes())?;
        Ok(results)
    }
}
