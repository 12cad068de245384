//! The workspace's history: one append-only JSON-lines log (`history.jsonl`) of every
//! evaluation with the model's training data (sessions and edit revisions, from the model file),
//! so which data made which model, and how it drove, is on record. Each entry is one synced
//! append; a torn last line (a kill mid-write) is skipped on reading.

use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::Path;

use super::protocol::EvalReport;
use crate::model::file::{SessionRef, read_meta};
use crate::recording::clock::{self, Civil};

/// The log's file name in the workspace.
pub const HISTORY: &str = "history.jsonl";

/// One line of the log.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Entry {
    /// An evaluation.
    Eval {
        /// When, RFC 3339 UTC.
        at: String,
        /// The sessions the model was trained on, as its file says.
        #[serde(default)]
        trained_on: Vec<SessionRef>,
        /// The result.
        result: Box<EvalReport>,
    },
}

/// Appends an evaluation of `report.model`.
pub fn record_eval(workspace: &Path, report: &EvalReport) -> std::io::Result<()> {
    let trained_on = std::fs::read(&report.model)
        .ok()
        .and_then(|bytes| read_meta(Path::new(&report.model), &bytes).ok())
        .and_then(|m| m.training)
        .map(|t| t.sessions)
        .unwrap_or_default();
    let entry = Entry::Eval {
        at: Civil::from_unix_ms(clock::now_unix_ms()).rfc3339(),
        trained_on,
        result: Box::new(report.clone()),
    };
    let mut line = serde_json::to_string(&entry).map_err(std::io::Error::other)?;
    line.push('\n');
    std::fs::create_dir_all(workspace)?;
    let mut file =
        std::fs::OpenOptions::new().create(true).append(true).open(workspace.join(HISTORY))?;
    file.write_all(line.as_bytes())?;
    file.sync_data()
}

/// Every readable entry, oldest first, and a warning per unreadable line (naming it).
pub fn read(workspace: &Path) -> (Vec<Entry>, Vec<String>) {
    let path = workspace.join(HISTORY);
    let Ok(text) = std::fs::read_to_string(&path) else { return (Vec::new(), Vec::new()) };
    let mut warnings = Vec::new();
    let entries = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .filter_map(|(i, l)| match serde_json::from_str(l) {
            Ok(e) => Some(e),
            Err(e) => {
                warnings.push(format!("{}:{}: skipped: {e}", path.display(), i + 1));
                None
            }
        })
        .collect();
    (entries, warnings)
}

/// The latest evaluation of the model at `model` (as the report names it, or the same file by
/// another spelling of its path).
pub fn last_eval_of(workspace: &Path, model: &str) -> Option<EvalReport> {
    let wanted = std::fs::canonicalize(model).ok();
    let (entries, _) = read(workspace);
    entries.into_iter().rev().find_map(|entry| match entry {
        Entry::Eval { result, .. }
            if result.model == model
                || (wanted.is_some() && std::fs::canonicalize(&result.model).ok() == wanted) =>
        {
            Some(*result)
        }
        Entry::Eval { .. } => None,
    })
}

/// One model's line of the iterations table.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Iteration {
    /// 1 for the first model evaluated in the workspace.
    pub iteration: usize,
    /// The model file.
    pub model: String,
    /// Training frames, from the model file.
    pub frames: usize,
    /// Training sessions.
    pub sessions: usize,
    /// Highest set speed it passed at.
    pub max_stable_speed_mph: Option<f64>,
    /// ALT at that speed.
    pub alt_s: Option<f64>,
    /// Edge check at that speed.
    pub edge_check: Option<bool>,
    /// Whether any run passed.
    pub pass: bool,
    /// Runs on record.
    pub evaluations: usize,
}

/// The iterations table: one row per model, in the order first evaluated.
pub fn iterations(entries: &[Entry]) -> Vec<Iteration> {
    let mut order: Vec<String> = Vec::new();
    let mut by_model: BTreeMap<String, Vec<(&EvalReport, &Vec<SessionRef>)>> = BTreeMap::new();
    for Entry::Eval { result, trained_on, .. } in entries {
        if !by_model.contains_key(&result.model) {
            order.push(result.model.clone());
        }
        by_model.entry(result.model.clone()).or_default().push((result, trained_on));
    }
    order
        .into_iter()
        .enumerate()
        .map(|(i, model)| {
            let runs = &by_model[&model];
            let speed = |r: &EvalReport| r.set_speed_mph.unwrap_or(r.speed_cap_mph);
            let best = runs
                .iter()
                .filter(|(r, _)| r.verdict.pass)
                .max_by(|a, b| speed(a.0).total_cmp(&speed(b.0)));
            let trained_on = runs.last().map(|(_, t)| *t);
            Iteration {
                iteration: i + 1,
                frames: trained_on.map_or(0, |t| t.iter().map(|s| s.frames).sum()),
                sessions: trained_on.map_or(0, Vec::len),
                max_stable_speed_mph: best.map(|(r, _)| speed(r)),
                alt_s: best.and_then(|(r, _)| r.alt_s),
                edge_check: best.map(|(r, _)| r.verdict.edge_check),
                pass: best.is_some(),
                evaluations: runs.len(),
                model,
            }
        })
        .collect()
}
