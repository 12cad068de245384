//! The workspace's history: one append-only JSON-lines log (`history.jsonl`) of every recorded
//! session, training run and evaluation, so which data made which model (sessions and edit
//! revisions, with the settings), and how it drove, is on record. Each entry is one synced
//! append; a torn last line (a kill mid-write) is skipped on reading.

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write as _;
use std::path::Path;

use super::protocol::EvalReport;
use crate::model::file::{SessionRef, TrainingInfo, read_meta};
use crate::recording::Session;
use crate::recording::clock::{self, Civil};
use crate::recording::stats::SessionStats;
use crate::sim::race::{Incident, IncidentKind};
use crate::sim::track::Segment;
use crate::train::TrainReport;

/// The log's file name in the workspace.
pub const HISTORY: &str = "history.jsonl";

/// One line of the log.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Entry {
    /// A recording finished (or was resumed and finished again).
    Session {
        /// When, RFC 3339 UTC.
        at: String,
        /// The session folder.
        session: String,
        /// Frames in it.
        frames: usize,
        /// Laps driven, when the sidecar knows.
        laps: Option<u32>,
        /// Who drove: `human` or `expert-script`.
        driver: String,
        /// The model that drove (autonomous, DAgger or intervened-on frames).
        model: Option<String>,
        /// Frames the expert drove after taking over from the model.
        intervention_frames: usize,
        /// Takeovers.
        interventions: u32,
    },
    /// A training run finished (or was cancelled with an epoch done, keeping its best weights).
    Train {
        /// When, RFC 3339 UTC.
        at: String,
        /// The model file written.
        model: String,
        /// Laps of driving in its sessions, where their sidecars know.
        laps: Option<u32>,
        /// The data (sessions and edit revisions) and settings, as the model file says.
        training: TrainingInfo,
        /// Losses per stage and epoch.
        report: TrainReport,
    },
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

fn now() -> String {
    Civil::from_unix_ms(clock::now_unix_ms()).rfc3339()
}

/// Appends one entry as one synced write.
pub fn append(workspace: &Path, entry: &Entry) -> std::io::Result<()> {
    let mut line = serde_json::to_string(entry).map_err(std::io::Error::other)?;
    line.push('\n');
    std::fs::create_dir_all(workspace)?;
    let mut file =
        std::fs::OpenOptions::new().create(true).append(true).open(workspace.join(HISTORY))?;
    file.write_all(line.as_bytes())?;
    file.sync_data()
}

/// Appends an evaluation of `report.model`.
pub fn record_eval(workspace: &Path, report: &EvalReport) -> std::io::Result<()> {
    let trained_on = std::fs::read(&report.model)
        .ok()
        .and_then(|bytes| read_meta(Path::new(&report.model), &bytes).ok())
        .and_then(|m| m.training)
        .map(|t| t.sessions)
        .unwrap_or_default();
    append(workspace, &Entry::Eval { at: now(), trained_on, result: Box::new(report.clone()) })
}

/// Appends the session in `dir` as it is on disk now.
pub fn record_session(workspace: &Path, dir: &Path) -> std::io::Result<()> {
    let session = Session::open(dir).map_err(std::io::Error::other)?;
    let stats = SessionStats::of(&session);
    let records = session.frames.iter().filter_map(|f| f.record.as_ref());
    let (mut intervention_frames, mut ids) = (0, std::collections::BTreeSet::new());
    for r in records {
        if let Some(id) = r.intervention {
            intervention_frames += 1;
            ids.insert(id);
        }
    }
    let info = session.info.as_ref();
    append(
        workspace,
        &Entry::Session {
            at: now(),
            session: dir.display().to_string(),
            frames: session.frames.len(),
            laps: stats.laps_driven,
            driver: info.map_or_else(|| "unknown".into(), |i| i.driver.to_string()),
            model: info.and_then(|i| i.model.clone()),
            intervention_frames,
            interventions: ids.len() as u32,
        },
    )
}

/// Laps of driving in `sessions`, where every sidecar knows them.
pub fn laps_of(sessions: &[Session]) -> Option<u32> {
    sessions.iter().map(|s| SessionStats::of(s).laps_driven).sum()
}

/// Appends a training run that wrote `model` (its file names the data and settings).
pub fn record_training(
    workspace: &Path,
    model: &Path,
    laps: Option<u32>,
    report: &TrainReport,
) -> std::io::Result<()> {
    let bytes = std::fs::read(model)?;
    let meta = read_meta(model, &bytes).map_err(std::io::Error::other)?;
    append(
        workspace,
        &Entry::Train {
            at: now(),
            model: model.display().to_string(),
            laps,
            training: meta.training.unwrap_or_default(),
            report: report.clone(),
        },
    )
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

/// How a model's path is compared: the file itself where it exists, so that two spellings of
/// one path (relative, absolute) are one model.
fn model_key(path: &str) -> String {
    std::fs::canonicalize(path).map_or_else(|_| path.to_owned(), |p| p.display().to_string())
}

/// The latest evaluation of the model at `model` (as the report names it, or the same file by
/// another spelling of its path).
pub fn last_eval_of(workspace: &Path, model: &str) -> Option<EvalReport> {
    let wanted = model_key(model);
    let (entries, _) = read(workspace);
    entries.into_iter().rev().find_map(|entry| match entry {
        Entry::Eval { result, .. }
            if result.model == model || model_key(&result.model) == wanted =>
        {
            Some(*result)
        }
        _ => None,
    })
}

/// One model's line of the iterations table.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Iteration {
    /// 1 for the first model trained or evaluated in the workspace.
    pub iteration: usize,
    /// The model file.
    pub model: String,
    /// Laps of driving in its training data, where the sessions' sidecars know.
    pub laps: Option<u32>,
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

/// What the log says about one model.
#[derive(Default)]
struct ModelRecord<'a> {
    name: String,
    trained_on: Option<&'a [SessionRef]>,
    laps: Option<u32>,
    evals: Vec<&'a EvalReport>,
}

/// The record of the model at `name`, added in order on first sight.
fn record_of<'m, 'a>(
    order: &mut Vec<String>,
    models: &'m mut BTreeMap<String, ModelRecord<'a>>,
    name: &str,
) -> &'m mut ModelRecord<'a> {
    let key = model_key(name);
    if !order.contains(&key) {
        order.push(key.clone());
    }
    models.entry(key).or_insert_with(|| ModelRecord { name: name.to_owned(), ..Default::default() })
}

/// The iterations table: one row per model, in the order first trained or evaluated.
pub fn iterations(entries: &[Entry]) -> Vec<Iteration> {
    let mut order: Vec<String> = Vec::new();
    let mut models: BTreeMap<String, ModelRecord> = BTreeMap::new();
    let mut session_laps: BTreeMap<String, Option<u32>> = BTreeMap::new();
    for entry in entries {
        match entry {
            Entry::Session { session, laps, .. } => {
                session_laps.insert(model_key(session), *laps);
            }
            Entry::Train { model: name, laps, training, .. } => {
                let m = record_of(&mut order, &mut models, name);
                m.trained_on = Some(&training.sessions);
                m.laps = *laps;
            }
            Entry::Eval { result, trained_on, .. } => {
                let m = record_of(&mut order, &mut models, &result.model);
                if m.trained_on.is_none() {
                    m.trained_on = Some(trained_on);
                }
                m.evals.push(result);
            }
        }
    }
    order
        .iter()
        .enumerate()
        .map(|(i, key)| {
            let m = &models[key];
            let speed = |r: &EvalReport| r.set_speed_mph.unwrap_or(r.speed_cap_mph);
            let best = m
                .evals
                .iter()
                .filter(|r| r.verdict.pass)
                .max_by(|a, b| speed(a).total_cmp(&speed(b)));
            let trained_on = m.trained_on.unwrap_or_default();
            // A model trained elsewhere: its laps from the sessions the log recorded.
            let laps = m.laps.or_else(|| {
                let laps: Option<u32> = trained_on
                    .iter()
                    .map(|s| session_laps.get(&model_key(&s.path)).copied().flatten())
                    .sum();
                laps.filter(|_| !trained_on.is_empty())
            });
            Iteration {
                iteration: i + 1,
                model: m.name.clone(),
                laps,
                frames: trained_on.iter().map(|s| s.frames).sum(),
                sessions: trained_on.len(),
                max_stable_speed_mph: best.map(|r| speed(r)),
                alt_s: best.and_then(|r| r.alt_s),
                edge_check: best.map(|r| r.verdict.edge_check),
                pass: best.is_some(),
                evaluations: m.evals.len(),
            }
        })
        .collect()
}

/// How often evaluations went wrong in one segment of one track, over the workspace.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct SegmentFailures {
    /// The track.
    pub track: String,
    /// The turn or straight.
    pub segment: Segment,
    /// Collisions there.
    pub collisions: u32,
    /// Edge excursions there.
    pub edge_excursions: u32,
    /// Evaluation runs with at least one incident there.
    pub runs: usize,
}

/// The edge excursions and collisions of the latest evaluations on `track`, oldest first, at
/// most `limit` of them: the track map's marks of past runs, and failures to practise.
pub fn past_incidents(entries: &[Entry], track: &str, limit: usize) -> Vec<Incident> {
    let mut out: Vec<Incident> = entries
        .iter()
        .rev()
        .filter_map(|e| match e {
            Entry::Eval { result, .. } if result.track == track => Some(&result.incidents),
            _ => None,
        })
        .flat_map(|incidents| incidents.iter().rev().copied())
        .take(limit)
        .collect();
    out.reverse();
    out
}

/// The segments where the history's evaluations collided or left the lane, most collisions
/// first (then most excursions).
pub fn failing_segments(entries: &[Entry]) -> Vec<SegmentFailures> {
    let mut tally: BTreeMap<(String, Segment), SegmentFailures> = BTreeMap::new();
    for entry in entries {
        let Entry::Eval { result, .. } = entry else { continue };
        let mut seen = BTreeSet::new();
        for incident in &result.incidents {
            let key = (result.track.clone(), incident.segment);
            let row = tally.entry(key.clone()).or_insert_with(|| SegmentFailures {
                track: result.track.clone(),
                segment: incident.segment,
                collisions: 0,
                edge_excursions: 0,
                runs: 0,
            });
            match incident.kind {
                IncidentKind::Collision => row.collisions += 1,
                IncidentKind::EdgeExcursion => row.edge_excursions += 1,
            }
            if seen.insert(key) {
                row.runs += 1;
            }
        }
    }
    let mut rows: Vec<SegmentFailures> = tally.into_values().collect();
    rows.sort_by_key(|r| std::cmp::Reverse((r.collisions, r.edge_excursions)));
    rows
}
