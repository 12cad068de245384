//! A model driving the built-in simulator end to end: a linear steering head fitted to the
//! scripted expert's frames on the fast backbone's features, then driving laps from the camera.

use std::ops::ControlFlow;

use candle_core::{DType, Device, Tensor};
use pitwall::model::file::ModelMeta;
use pitwall::model::pilot::ModelDriver;
use pitwall::model::pilotnet::FEATURES;
use pitwall::model::preprocess::{Input, batch_tensor};
use pitwall::model::{Model, PilotNet, Preprocessor};
use pitwall::sim::car::MPS_PER_MPH;
use pitwall::sim::expert::{ExpertConfig, LinePolicy, SpeedMode};
use pitwall::sim::run::{Pacing, RunOptions, run, run_expert};
use pitwall::sim::simulator::{CameraRequest, SimConfig};
use pitwall::sim::track::Track;

/// Expert frames of the speedway at `mph`: preprocessed center images and steering labels.
fn expert_frames(track: &std::sync::Arc<Track>, mph: f64, laps: u32) -> (Vec<Input>, Vec<f32>) {
    let options = RunOptions {
        track: track.clone(),
        sim: SimConfig { speed_cap_mph: mph, ..SimConfig::default() },
        expert: ExpertConfig {
            speed: SpeedMode::Cruise { set_mps: mph * MPS_PER_MPH },
            line: LinePolicy::Diverse,
            seed: 11,
            ..ExpertConfig::default()
        },
        laps,
        cameras: CameraRequest { jpeg: false, ..CameraRequest::CENTER_JPEG },
        pacing: Pacing::Headless,
    };
    let mut pre = Preprocessor::new(pitwall::model::PreprocessSpec::default());
    let (mut inputs, mut labels) = (Vec::new(), Vec::new());
    let report = run_expert(&options, |frame, command| {
        let c = frame.cameras.center.as_ref().unwrap();
        inputs.push(pre.rgb(c.width, c.height, &c.rgb).unwrap());
        labels.push(command.steering as f32);
        ControlFlow::Continue(())
    });
    assert!(report.completed);
    (inputs, labels)
}

/// Speed of the end-to-end test's expert lap and of the model's lap.
const MPH: f64 = 35.0;

#[test]
fn a_fitted_model_drives_the_built_in_simulator() {
    // The wiring under test: preprocessing, the network, a model file, the policy and the
    // cruise control driving the simulator from its camera. To stay fast the backbone keeps
    // its seeded random weights (frozen, as in the method's second stage), and the steering
    // head is set to the ridge-regression readout of those features fitted to the expert's
    // steering on its own lap: fc1's first unit computes w.f + b (+10 to stay in ELU's linear
    // part), fc2 and fc3 pass it on, fc4 takes the 10 off. Training proper is the trainer's.
    let track = Track::builtin("speedway").unwrap();
    let (inputs, labels) = expert_frames(&track, MPH, 1);
    let labels: Vec<f64> = labels.into_iter().map(f64::from).collect();
    let (varmap, net) = PilotNet::seeded(2024).unwrap();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for chunk in inputs.chunks(100) {
        let f = net.features(&batch_tensor(chunk).unwrap(), None).unwrap();
        for row in f.to_dtype(DType::F64).unwrap().to_vec2::<f64>().unwrap() {
            rows.push(row);
        }
    }
    let (w, b) = ridge(&rows, &labels, 0.1);
    let fitted: Vec<f64> = rows.iter().map(|f| dot(f, &w) + b).collect();
    let mse =
        fitted.iter().zip(&labels).map(|(p, y)| (p - y).powi(2)).sum::<f64>() / labels.len() as f64;
    let mean = labels.iter().sum::<f64>() / labels.len() as f64;
    let var = labels.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / labels.len() as f64;
    assert!(mse < var * 0.2, "the readout explains the steering: mse {mse} vs variance {var}");
    set_linear_head(&varmap, &w, b);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fitted.safetensors");
    let mut meta = ModelMeta::untrained();
    meta.heads.steering.trained = true;
    Model::from_varmap(&varmap, meta).unwrap().save(&path).unwrap();

    let policy = pitwall::model::pilot::load_policy(&path, MPH).unwrap();
    let mut driver = ModelDriver::new(policy);
    let options = RunOptions {
        track,
        sim: SimConfig { speed_cap_mph: MPH + 5.0, ..SimConfig::default() },
        expert: ExpertConfig::default(),
        laps: 1,
        cameras: CameraRequest { jpeg: false, ..CameraRequest::CENTER_JPEG },
        pacing: Pacing::Headless,
    };
    let report = run(&options, &mut driver, |_, _| ControlFlow::Continue(()));
    assert!(driver.errors.is_empty(), "{:?}", driver.errors);
    assert!(report.completed, "the model completes a lap: {report:?}");
    assert_eq!(report.laps[0].collisions, 0, "{report:?}");
    assert!(report.laps[0].edge_excursions <= 2, "it keeps to the road: {report:?}");
    assert!(
        (report.max_speed_mph - MPH).abs() < 2.5,
        "the cruise control holds the speed: {report:?}"
    );

    // The same model through the evaluation protocol, headless, recorded in the history.
    let bin = env!("CARGO_BIN_EXE_pitwall");
    let ws = dir.path().join("ws");
    let out = std::process::Command::new(bin)
        .args(["eval", "--laps", "1", "--set-speed", &MPH.to_string(), "--json", "--model"])
        .arg(&path)
        .arg("--workspace")
        .arg(&ws)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let eval: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(eval["verdict"]["pass"], true, "{eval}");
    assert_eq!(eval["laps"].as_array().unwrap().len(), 1);
    assert!(eval["alt_s"].as_f64().unwrap() > 10.0);
    let out = std::process::Command::new(bin)
        .args(["history", "--json", "--workspace"])
        .arg(&ws)
        .output()
        .unwrap();
    let history: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(history["iterations"][0]["max_stable_speed_mph"], MPH, "{history}");
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Ridge regression y ~ w.x + b in the dual form (n samples < d features), with the penalty
/// `rel` times the mean squared norm of the centred samples.
fn ridge(x: &[Vec<f64>], y: &[f64], rel: f64) -> (Vec<f64>, f64) {
    let (n, d) = (x.len(), x[0].len());
    let mu: Vec<f64> = (0..d).map(|j| x.iter().map(|r| r[j]).sum::<f64>() / n as f64).collect();
    let y_mean = y.iter().sum::<f64>() / n as f64;
    let xc: Vec<Vec<f64>> =
        x.iter().map(|r| r.iter().zip(&mu).map(|(v, m)| v - m).collect()).collect();
    let flat: Vec<f64> = xc.iter().flatten().copied().collect();
    let t = Tensor::from_vec(flat, (n, d), &Device::Cpu).unwrap();
    let mut k: Vec<Vec<f64>> = t.matmul(&t.t().unwrap()).unwrap().to_vec2().unwrap();
    let lambda = rel * (0..n).map(|i| k[i][i]).sum::<f64>() / n as f64;
    for (i, row) in k.iter_mut().enumerate() {
        row[i] += lambda;
    }
    // Cholesky: K = L L^T, then two triangular solves for alpha.
    let mut l = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let s = k[i][j] - dot(&l[i][..j], &l[j][..j]);
            l[i][j] = if i == j { s.sqrt() } else { s / l[j][j] };
        }
    }
    let mut z = vec![0.0; n];
    for i in 0..n {
        z[i] = (y[i] - y_mean - dot(&l[i][..i], &z[..i])) / l[i][i];
    }
    let mut alpha = vec![0.0; n];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|j| l[j][i] * alpha[j]).sum();
        alpha[i] = (z[i] - s) / l[i][i];
    }
    let w: Vec<f64> = (0..d).map(|j| (0..n).map(|i| alpha[i] * xc[i][j]).sum()).collect();
    let b = y_mean - dot(&mu, &w);
    (w, b)
}

/// Sets the steering head to compute exactly `w.f + b` (see the test's comment).
fn set_linear_head(varmap: &candle_nn::VarMap, w: &[f64], b: f64) {
    const LIFT: f64 = 10.0;
    let data = varmap.data().lock().unwrap();
    let set = |name: &str, values: Vec<f64>| {
        let var = &data[name];
        let values: Vec<f32> = values.iter().map(|v| *v as f32).collect();
        var.set(&Tensor::from_vec(values, var.shape(), &Device::Cpu).unwrap()).unwrap();
    };
    let one_hot = |rows: usize, cols: usize, first: &[f64]| {
        let mut v = vec![0.0; rows * cols];
        v[..first.len()].copy_from_slice(first);
        v
    };
    set("steering.fc1.weight", one_hot(100, FEATURES, w));
    set("steering.fc1.bias", one_hot(100, 1, &[b + LIFT]));
    set("steering.fc2.weight", one_hot(50, 100, &[1.0]));
    set("steering.fc2.bias", vec![0.0; 50]);
    set("steering.fc3.weight", one_hot(10, 50, &[1.0]));
    set("steering.fc3.bias", vec![0.0; 10]);
    set("steering.fc4.weight", one_hot(1, 10, &[1.0]));
    set("steering.fc4.bias", vec![-LIFT]);
}
