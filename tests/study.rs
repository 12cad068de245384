//! Studies: the study file and its errors, cell keys, the report from a fixture of cells, and
//! the tiny study end to end through the binary (two jobs; resumed after SIGKILL). DAgger
//! studies are in `study_dagger.rs`.

mod study_support;

use std::collections::BTreeMap;
use std::io::BufRead as _;
use std::os::unix::process::CommandExt as _;
use std::path::{Path, PathBuf};
use std::process::Stdio;

use pitwall::eval::{EvalReport, SweepReport, Verdict};
use pitwall::sim::race::LapRecord;
use pitwall::study::plan::Amount;
use pitwall::study::report::{self, CellResult, CellSummary, SweepDone};
use pitwall::study::{Judge, Study, cells};

use study_support::{TINY, parse_err, pitwall, read};

#[test]
fn the_fixture_and_every_preset_parse() {
    let tiny = Study::parse(TINY, "tiny").unwrap();
    assert_eq!(tiny.track, "lake");
    assert_eq!(tiny.conditions.laps, [1, 2]);
    assert_eq!(tiny.train.epochs, 1);
    assert_eq!(tiny.train.judge, [Judge::Best, Judge::Last]);
    for (name, _) in pitwall::study::spec::PRESETS {
        let study = Study::preset(name).unwrap();
        assert_eq!(study.name, name);
    }
    assert!(Study::preset("table9").unwrap_err().to_string().contains("table3, table4"));
}

#[test]
fn a_broken_study_file_names_the_field() {
    let cases = [
        ("epochs = 1", "epochs = 0", "`train.epochs`"),
        ("speed_mph = 30", "speed_mph = 300", "`data.speeds_mph`"),
        ("laps = [1, 2]", "laps = [1, 1]", "`conditions.laps` lists 1 twice"),
        ("laps = [1, 2]", "laps = []", "`conditions.laps`"),
        ("seeds = [1]", "seeds = []", "`seeds`"),
        ("speeds_mph = [20, 30]", "speeds_mph = []", "`eval.speeds_mph`"),
        ("judge = [\"best\", \"last\"]", "judge = [\"best\", \"worst\"]", "worst"),
        ("epochs = 1", "epochs = 1\nepoch = 2", "epoch"),
        ("line = \"diverse\"", "line = \"wiggly\"", "wiggly"),
    ];
    for (from, to, expected) in cases {
        let text = TINY.replacen(from, to, 1);
        assert_ne!(text, TINY, "{from} is in the fixture");
        let message = parse_err(&text);
        assert!(message.starts_with("study file bad.toml"), "{message}");
        assert!(message.contains(expected), "{to}: {message}");
    }
    let message = parse_err(&TINY.replacen("speed_mph = 30", "", 1));
    assert!(message.contains("`data.speed_mph` is missing"), "{message}");
}

fn tiny_with(edit: impl FnOnce(&mut Study)) -> Study {
    let mut study = Study::parse(TINY, "tiny").unwrap();
    edit(&mut study);
    study
}

#[test]
fn cell_keys_change_only_with_what_produces_the_cell() {
    let base = cells(&tiny_with(|_| {}), 1700.0);
    assert_eq!(base.len(), 2);
    // Both amounts train on one recording, long enough for the longer.
    assert_eq!(base[0].data_key, base[1].data_key);
    assert_eq!((base[0].amount, base[1].amount), (Amount::Laps(1), Amount::Laps(2)));
    assert!(base.iter().all(|c| c.record_laps == 2));
    assert_ne!(base[0].train_key, base[1].train_key);

    let epochs = cells(&tiny_with(|s| s.train.epochs = 3), 1700.0);
    for (a, b) in base.iter().zip(&epochs) {
        assert_eq!(a.data_key, b.data_key, "epochs must not re-record");
        assert_ne!(a.train_key, b.train_key, "epochs must retrain");
        assert_ne!(a.sweep_key, b.sweep_key, "a retrained model must be swept again");
    }
    let speeds = cells(&tiny_with(|s| s.eval.speeds_mph = vec![25.0, 30.0]), 1700.0);
    for (a, b) in base.iter().zip(&speeds) {
        assert_eq!((&a.data_key, &a.train_key), (&b.data_key, &b.train_key));
        assert_ne!(a.sweep_key, b.sweep_key);
    }
    // Judging another epoch needs no retraining: the run writes both models.
    let judged = cells(&tiny_with(|s| s.train.judge = vec![Judge::Last]), 1700.0);
    assert_eq!(base[0].train_key, judged[0].train_key);
    let seeds = cells(&tiny_with(|s| s.seeds = vec![1, 2]), 1700.0);
    assert_eq!(seeds.len(), 4);
    assert_eq!(seeds[0].train_key, base[0].train_key, "seed 1's cells are unchanged");
    assert_ne!(seeds[2].data_key, base[0].data_key, "seed 2 records its own laps");
    // Equal frame budgets: enough laps at each speed to hold the budget.
    let frames = cells(
        &tiny_with(|s| {
            s.data.speed_mph = None;
            s.data.speeds_mph = vec![30.0, 60.0];
            s.conditions.laps.clear();
            s.conditions.frames = vec![3000];
        }),
        1700.0,
    );
    // 1,268 frames a lap at 30 mph and 634 at 60, and one lap more for the start from rest.
    assert_eq!(frames.iter().map(|c| c.record_laps).collect::<Vec<_>>(), [4, 6]);
    assert_eq!(frames[0].sweep_mph, [20.0, 30.0]);
    assert_eq!(frames[1].sweep_mph, [20.0, 30.0]);
    let capped = cells(&tiny_with(|s| s.eval.speeds_mph = vec![20.0, 40.0]), 1700.0);
    assert_eq!(capped[0].sweep_mph, [20.0], "no sweep speed above the data's 30 mph");
}

fn eval(mph: f64, pass: bool, alt_s: f64, edges: u32) -> EvalReport {
    let lap = LapRecord {
        time_s: alt_s,
        edge_excursions: 0,
        edge_time_s: 0.0,
        collisions: 0,
        max_speed_mph: mph,
    };
    EvalReport {
        model: "m.safetensors".into(),
        track: "lake".into(),
        world: None,
        laps_requested: 5,
        set_speed_mph: Some(mph),
        speed_cap_mph: mph,
        laps: if pass { vec![lap; 5] } else { vec![lap] },
        verdict: Verdict {
            pass,
            edge_check: edges == 0,
            reason: if pass { "all 5 laps".into() } else { "collision in lap 2".into() },
        },
        alt_s: pass.then_some(alt_s),
        edge_excursions: edges,
        edge_excursions_per_lap: f64::from(edges) / 5.0,
        edge_time_s: 0.0,
        mean_abs_offset_m: 0.3,
        max_speed_mph: mph,
        sim_s: 100.0,
        wall_s: 1.0,
        interventions: None,
        incidents: Vec::new(),
    }
}

fn cell(id: usize, laps: u32, seed: u64, rows: Vec<EvalReport>) -> CellResult {
    let max =
        rows.iter().filter(|r| r.verdict.pass).filter_map(|r| r.set_speed_mph).reduce(f64::max);
    let done = SweepDone {
        key: String::new(),
        judge: Judge::Last,
        sweep: SweepReport { rows, max_stable_speed_mph: max },
    };
    CellResult {
        cell: CellSummary {
            id,
            speed_mph: 80.0,
            amount: Amount::Laps(laps),
            seed,
            dir: format!("cells/{id}"),
        },
        train: None,
        sweeps: BTreeMap::from([("last".to_owned(), done)]),
    }
}

#[test]
fn the_report_takes_the_median_over_seeds_with_the_range() {
    let study = tiny_with(|s| {
        s.train.judge = vec![Judge::Last];
        s.seeds = vec![1, 2, 3];
        s.compare = pitwall::study::spec::Compare::Table3;
    });
    let results = vec![
        cell(0, 1, 1, vec![eval(30.0, true, 200.0, 0), eval(50.0, false, 0.0, 0)]),
        cell(1, 1, 2, vec![eval(30.0, true, 198.0, 1), eval(50.0, true, 120.0, 2)]),
        cell(2, 1, 3, vec![eval(30.0, false, 0.0, 0), eval(50.0, false, 0.0, 0)]),
        cell(3, 2, 1, vec![eval(30.0, true, 190.0, 0), eval(50.0, true, 118.0, 0)]),
    ];
    let rows = report::rows(&study, &results);
    assert_eq!(rows.len(), 2);
    let one = &rows[0];
    assert_eq!(one.amount, Amount::Laps(1));
    assert_eq!((one.seeds, one.passed), (3, 2));
    // 30, 50 and a seed that passed nowhere (0): median 30, range 0-50.
    assert_eq!(one.speed_median, Some(30.0));
    assert_eq!(one.speed_range, Some((0.0, 50.0)));
    // ALT at each seed's own max speed: 200 at 30 mph, 120 at 50.
    assert_eq!(one.alt_median, Some(160.0));
    assert_eq!(one.edge_clean, 1, "seed 2 left the edge line at its 50 mph");
    let md = report::markdown(&study, &rows, 4, 6);
    assert!(
        md.contains(
            "| 1 lap at 80 mph | - | 30 (0-50) | 2 of 3 | 160.0 (120.0-200.0) | 1 of 2 | 3/3 |"
        ),
        "{md}"
    );
    assert!(md.contains("| 2 laps at 80 mph | - | 50 | yes | 118.0 | yes | 1/1 |"), "{md}");
    assert!(md.contains("## The method's Table III"), "{md}");
    assert!(md.contains("| 65 | 70 | yes | 84.19 | yes |"), "{md}");
    let csv = report::csv_rows(&results);
    assert_eq!(csv.len(), 8);
    assert_eq!((csv[2].eval_speed_mph, csv[2].pass, csv[2].edge_excursions), (30.0, true, 1));
}

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tiny-study.toml")
}

fn mtime(path: &Path) -> std::time::SystemTime {
    std::fs::metadata(path)
        .and_then(|m| m.modified())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn finished_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for cell in std::fs::read_dir(dir.join("cells")).unwrap() {
        for f in std::fs::read_dir(cell.unwrap().path()).unwrap() {
            let p = f.unwrap().path();
            if p.extension().is_some_and(|e| e == "json" || e == "safetensors") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn the_tiny_study_runs_end_to_end_and_resumes_after_sigkill() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    let out = pitwall()
        .arg("study")
        .arg(fixture())
        .arg("--out")
        .arg(&whole)
        .args(["--jobs", "2", "--json"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(stdout.matches("\"event\":\"cell_finished\"").count(), 2, "{stdout}");
    let md = read(&whole.join("results.md"));
    assert!(md.contains("2 of 2 cells finished"), "{md}");
    assert!(md.contains("| 1 lap at 30 mph |"), "{md}");
    assert!(md.contains("| 2 laps at 30 mph |"), "{md}");
    let csv = read(&whole.join("results.csv"));
    // 2 cells x 2 judged models x 2 speeds, and a header.
    assert_eq!(csv.lines().count(), 9, "{csv}");
    let history = read(&whole.join("history.jsonl"));
    assert_eq!(
        history.matches("\"kind\":\"session\"").count(),
        1,
        "one shared recording: {history}"
    );
    // Each run's best and final-epoch models.
    assert_eq!(history.matches("\"kind\":\"train\"").count(), 4, "{history}");
    assert_eq!(history.matches("\"kind\":\"eval\"").count(), 8, "{history}");
    // The 1-lap cell trained on the first lap of the 2-lap recording only.
    let trained: Vec<serde_json::Value> = finished_files(&whole)
        .iter()
        .filter(|p| p.ends_with("train.json"))
        .map(|p| serde_json::from_str(&read(p)).unwrap())
        .collect();
    let mut frames: Vec<u64> = trained.iter().map(|t| t["frames"].as_u64().unwrap()).collect();
    frames.sort_unstable();
    // The first lap starts from rest, so it holds a little more than half of two laps.
    assert!(frames[1] < frames[0] * 2 && frames[1] * 2 > frames[0] * 3, "{frames:?}");

    // Run again: nothing is redone.
    let before: Vec<_> = finished_files(&whole).iter().map(|p| (p.clone(), mtime(p))).collect();
    let again = pitwall().arg("study").arg("--out").arg(&whole).arg("--json").output().unwrap();
    assert!(again.status.success());
    assert!(String::from_utf8_lossy(&again.stdout).contains("\"to_run\":0"));
    for (p, t) in &before {
        assert_eq!(mtime(p), *t, "{} was rewritten", p.display());
    }

    // Kill a run (runner and cells, SIGKILL) just after its first cell finishes.
    let killed = tmp.path().join("killed");
    let mut child = pitwall()
        .arg("study")
        .arg(fixture())
        .arg("--out")
        .arg(&killed)
        .args(["--jobs", "2", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .process_group(0)
        .spawn()
        .unwrap();
    let lines = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
    let mut seen = Vec::new();
    for line in lines.map_while(Result::ok) {
        let finished = line.contains("\"event\":\"cell_finished\"");
        seen.push(line);
        if finished {
            break;
        }
    }
    let group = rustix::process::Pid::from_child(&child);
    // Pid 1 as a group would mean every process this user may signal.
    assert!(!group.is_init());
    rustix::process::kill_process_group(group, rustix::process::Signal::KILL).unwrap();
    let _ = child.wait();
    assert!(seen.iter().any(|l| l.contains("cell_finished")), "{seen:?}");
    let survivors: Vec<_> = finished_files(&killed)
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .map(|p| (p.clone(), mtime(p)))
        .collect();
    assert!(!survivors.is_empty());
    let resumed = pitwall()
        .arg("study")
        .arg("--out")
        .arg(&killed)
        .arg("--json")
        .args(["--jobs", "2"])
        .output()
        .unwrap();
    assert!(resumed.status.success(), "{}", String::from_utf8_lossy(&resumed.stderr));
    let resumed_out = String::from_utf8_lossy(&resumed.stdout);
    assert!(resumed_out.contains("\"to_run\":1"), "{resumed_out}");
    for (p, t) in &survivors {
        assert_eq!(mtime(p), *t, "{} of a finished cell was rewritten", p.display());
    }
    assert_eq!(read(&killed.join("results.csv")), read(&whole.join("results.csv")));
    assert_eq!(read(&killed.join("results.md")), read(&whole.join("results.md")));

    a_sweep_resumes_at_its_next_speed(&whole);
}

/// A sweep killed after its first speed goes on at the second: the first speed's run is read
/// back from the partial file (marked here, so a re-run would show), not run again.
fn a_sweep_resumes_at_its_next_speed(whole: &Path) {
    let sweep_file = finished_files(whole)
        .into_iter()
        .find(|p| p.file_name().unwrap().to_string_lossy().starts_with("sweep-last-"))
        .unwrap();
    let done: serde_json::Value = serde_json::from_str(&read(&sweep_file)).unwrap();
    let mut first = done["sweep"]["rows"][0].clone();
    first["mean_abs_offset_m"] = serde_json::json!(12.345);
    let name = sweep_file.file_name().unwrap().to_string_lossy().into_owned();
    let partial = sweep_file.with_file_name(format!("{name}.partial"));
    std::fs::write(&partial, format!("{first}\n{{\"torn\n")).unwrap();
    std::fs::remove_file(&sweep_file).unwrap();
    let again = pitwall().arg("study").arg("--out").arg(whole).arg("--json").output().unwrap();
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    let redone: serde_json::Value = serde_json::from_str(&read(&sweep_file)).unwrap();
    let rows = redone["sweep"]["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["mean_abs_offset_m"], 12.345, "the first speed was run again");
    let without_wall = |v: &serde_json::Value| {
        let mut v = v.clone();
        v.as_object_mut().unwrap().remove("wall_s");
        v
    };
    assert_eq!(
        without_wall(&rows[1]),
        without_wall(&done["sweep"]["rows"][1]),
        "the second speed's run is the same run"
    );
    assert!(!partial.exists());
}

#[test]
fn a_history_plot_without_a_passing_model_says_so_instead_of_drawing_infinite_axes() {
    let svg = pitwall::plot::svg(&pitwall::eval::plot::figures(&[])).unwrap();
    assert_eq!(svg.matches("no model has passed the protocol yet").count(), 2, "{svg}");
    assert!(!svg.contains("inf") && !svg.contains("NaN"), "{svg}");
}

#[test]
fn the_study_plots_draw_each_seed_the_median_and_the_methods_points() {
    let study = tiny_with(|s| {
        s.train.judge = vec![Judge::Last];
        s.data.speed_mph = Some(80.0);
        s.compare = pitwall::study::spec::Compare::Table3;
    });
    let results = vec![
        cell(0, 1, 1, vec![eval(30.0, true, 200.0, 0), eval(50.0, false, 0.0, 0)]),
        cell(1, 2, 1, vec![eval(30.0, true, 190.0, 0), eval(50.0, true, 118.0, 0)]),
    ];
    let rows = report::rows(&study, &results);
    let figures = pitwall::study::plots::figures(&study, &results, &rows);
    let names: Vec<&str> = figures.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["speed-vs-laps", "alt-vs-laps"]);
    let speed = &figures[0].1;
    assert_eq!(speed.series[0].points, [(1.0, 30.0), (2.0, 50.0)], "one dot per seed");
    assert_eq!(speed.series[1].points, [(1.0, 30.0), (2.0, 50.0)], "the median's line");
    assert_eq!(speed.series[2].points.len(), 7, "the method's Table III");
    assert_eq!(figures[1].1.series[0].points, [(1.0, 200.0), (2.0, 118.0)]);
    let svg = pitwall::plot::svg(std::slice::from_ref(speed)).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("laps of expert data"), "{svg}");
    let png = pitwall::plot::png(std::slice::from_ref(speed)).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}
