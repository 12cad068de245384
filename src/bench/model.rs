//! Model benchmarks: PilotNet forward latency for one frame (p50, p99) and batch-100 throughput
//! as a loaded model runs, preprocessing throughput (JPEG bytes to input, one thread), and
//! training throughput. The network has seeded random weights: speed does not depend on their
//! values.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use crate::model::file::{Model, ModelMeta};
use crate::model::pilotnet::PilotNet;
use crate::model::preprocess::{Input, PreprocessSpec, Preprocessor, batch_tensor};
use crate::sim::camera::{CameraId, CameraSpec, HEIGHT, Pose, Renderer, WIDTH, encode_jpeg};
use crate::sim::track::{Track, TrackPoint};
use crate::train::dataset::Sample;
use crate::train::{Dataset, TrainConfig, TrainEvent};

/// The model numbers of `pitwall bench`.
#[derive(Debug, Clone, Copy)]
pub struct ModelBench {
    /// Median single-frame forward time.
    pub infer_1_ms_p50: f64,
    /// 99th percentile single-frame forward time.
    pub infer_1_ms_p99: f64,
    /// The same on a thread of rayon's pool, as evaluation and training run the network.
    pub infer_1_pool_ms_p50: f64,
    /// Images per second through forward at batch 100.
    pub infer_100_images_per_s: f64,
    /// JPEG frames preprocessed per second on one thread.
    pub preprocess_images_per_s: f64,
    /// Training samples per second: batch 100, Adam, augmentation and dropout, full steps.
    pub train_samples_per_s: f64,
}

/// Runs the model benchmarks (about 10 seconds). `NaN` marks a number that could not be taken.
pub fn run(track: &Track, effort: super::Effort) -> ModelBench {
    let jpegs = center_jpegs(track, 32);
    let mut pre = Preprocessor::new(PreprocessSpec::default());
    let inputs: Vec<Input> = jpegs.iter().filter_map(|j| pre.jpeg(j).ok()).collect();

    let started = Instant::now();
    let mut done = 0usize;
    while started.elapsed().as_secs_f64() < effort.seconds(2.0) {
        for j in &jpegs {
            if pre.jpeg(j).is_ok() {
                done += 1;
            }
        }
    }
    let preprocess_images_per_s = done as f64 / started.elapsed().as_secs_f64();

    // A loaded model's network (weights that take no gradient), as `bench --conv` times it and
    // as evaluation, the drive screen and `serve` run it.
    let loaded = PilotNet::seeded(1).and_then(|(varmap, _)| {
        Model::from_varmap(&varmap, ModelMeta::untrained()).map_err(candle_core::Error::wrap)
    });
    let Ok(Model { net, .. }) = loaded else {
        return ModelBench {
            infer_1_ms_p50: f64::NAN,
            infer_1_ms_p99: f64::NAN,
            infer_1_pool_ms_p50: f64::NAN,
            infer_100_images_per_s: f64::NAN,
            preprocess_images_per_s,
            train_samples_per_s: f64::NAN,
        };
    };
    let forward = |batch: &[&Input]| -> Option<f64> {
        let t = Instant::now();
        let x = batch_tensor(batch.iter().copied()).ok()?;
        let (s, _) = net.forward(&x, false).ok()?;
        std::hint::black_box(s.to_vec1::<f32>().ok()?);
        Some(t.elapsed().as_secs_f64())
    };
    // Warm up allocators and thread pools, then time.
    for input in inputs.iter().take(10) {
        let _ = forward(&[input]);
    }
    // One frame at a time, cycling through the frames, milliseconds each.
    let frame_times = || {
        let mut times: Vec<f64> = Vec::new();
        let started = Instant::now();
        while started.elapsed().as_secs_f64() < effort.seconds(3.0)
            || times.len() < effort.count(100)
        {
            match forward(&[&inputs[times.len() % inputs.len()]]) {
                Some(s) => times.push(s * 1e3),
                None => break,
            }
        }
        times
    };
    let mut single = frame_times();
    // The same from a pool thread, whose wait for the kernels' helper does not sleep.
    let mut pooled = crate::threads::on_pool(frame_times);
    let batch: Vec<&Input> = (0..100).map(|i| &inputs[i % inputs.len()]).collect();
    let _ = forward(&batch);
    let mut rates: Vec<f64> = (0..5).filter_map(|_| forward(&batch)).map(|s| 100.0 / s).collect();
    ModelBench {
        infer_1_ms_p50: super::percentile(&mut single, 0.5),
        infer_1_ms_p99: super::percentile(&mut single, 0.99),
        infer_1_pool_ms_p50: super::percentile(&mut pooled, 0.5),
        infer_100_images_per_s: super::median(&mut rates),
        preprocess_images_per_s,
        train_samples_per_s: train_rate(&inputs),
    }
}

/// One epoch of three batches of 100 through the real trainer (stage 1).
fn train_rate(inputs: &[Input]) -> f64 {
    let train = (0..300)
        .map(|i| Sample {
            input: inputs[i % inputs.len()].clone(),
            steering: ((i as f32) * 0.01).sin() * 0.2,
            throttle: 0.5,
            origin: (0, i),
            camera: 0,
        })
        .collect();
    let data = Dataset { train, ..Dataset::default() };
    let config = TrainConfig { epochs: 1, ..TrainConfig::default() };
    let mut rate = f64::NAN;
    let result = crate::train::train(None, &data, &config, &AtomicBool::new(false), |e| {
        if let TrainEvent::Epoch(e) = e {
            rate = e.samples_per_s;
        }
    });
    if result.is_ok() { rate } else { f64::NAN }
}

/// Center-camera JPEGs from around the lap.
fn center_jpegs(track: &Track, n: usize) -> Vec<Arc<[u8]>> {
    let mut renderer = Renderer::new();
    let mut rgb = vec![0u8; WIDTH * HEIGHT * 3];
    (0..n)
        .map(|k| {
            let s = k as f64 * track.length() / n as f64;
            let p = track.line.world(TrackPoint { s, d: 1.0 });
            let pose = Pose { x: p[0], y: p[1], heading: track.line.heading_at(s) };
            renderer.render_into(track, pose, &CameraSpec::dashboard(CameraId::Center), &mut rgb);
            encode_jpeg(&rgb, WIDTH as u32, HEIGHT as u32)
        })
        .collect()
}
