//! The model: shapes, model files (round trip, corrupt and foreign files), the steering-only
//! fallback to the cruise control, and the pilot thread. A model driving the built-in simulator
//! end to end is in `model_drives.rs`.

use std::path::Path;

use candle_core::{DType, Device, Tensor};
use pitwall::model::file::{METADATA_KEY, ModelMeta};
use pitwall::model::pilotnet::{ConvImpl, FEATURES, variables};
use pitwall::model::{Model, PilotEvent, PilotNet, Policy};

fn untrained(seed: u64) -> Model {
    let (varmap, _) = PilotNet::seeded(seed).unwrap();
    Model::from_varmap(&varmap, ModelMeta::untrained()).unwrap()
}

fn random_batch(n: usize) -> Tensor {
    Tensor::rand(0f32, 255f32, (n, 3, 80, 160), &Device::Cpu).unwrap()
}

#[test]
fn outputs_have_the_documented_shapes_and_the_seed_fixes_the_weights() {
    let model = untrained(7);
    let x = random_batch(4);
    assert_eq!(model.net.features(&x, None).unwrap().dims(), [4, FEATURES]);
    let (s, t) = model.net.forward(&x, true).unwrap();
    assert_eq!(s.dims(), [4]);
    assert_eq!(t.unwrap().dims(), [4]);
    let params: usize = variables().iter().map(|(_, s)| s.iter().product::<usize>()).sum();
    // 386,619 for the method's steering network, plus a second head of 255,271.
    assert_eq!(params, 386_619 + 255_271);
    let again = untrained(7);
    let other = untrained(8);
    let w = |m: &Model| {
        m.tensors()["backbone.conv1.weight"].flatten_all().unwrap().to_vec1::<f32>().unwrap()
    };
    assert_eq!(w(&model), w(&again));
    assert_ne!(w(&model), w(&other));
}

fn max_abs(t: &Tensor) -> f32 {
    t.abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar().unwrap()
}

fn assert_close(what: &str, got: &Tensor, want: &Tensor) {
    let diff = max_abs(&(got - want).unwrap());
    let scale = max_abs(want).max(1e-6);
    assert!(diff <= 1e-4 * scale, "{what}: largest difference {diff} against magnitude {scale}");
}

#[test]
fn the_fast_backbone_matches_stock_candle_in_training_and_inference() {
    // pitwall's convolution folds the input normalisation into the first layer and, when the
    // weights take gradients, runs the five layers as one op: features and every convolution
    // gradient must match stock candle's layer-by-layer network on the raw pixels.
    let (varmap, net) = PilotNet::seeded(3).unwrap();
    let (fast, stock) = (net.clone().with_conv(ConvImpl::Fast), net.with_conv(ConvImpl::Stock));
    let x = random_batch(3);
    let (f_fast, f_stock) = (fast.features(&x, None).unwrap(), stock.features(&x, None).unwrap());
    assert_close("features", &f_fast, &f_stock);
    let r = Tensor::rand(-1f32, 1f32, f_stock.dims(), &Device::Cpu).unwrap();
    let grads = |f: &Tensor| (f * &r).unwrap().sum_all().unwrap().backward().unwrap();
    let (g_fast, g_stock) = (grads(&f_fast), grads(&f_stock));
    let data = varmap.data().lock().unwrap();
    for (name, var) in data.iter().filter(|(name, _)| name.starts_with("backbone.")) {
        let (got, want) = (g_fast.get(var), g_stock.get(var));
        assert_close(&format!("{name} gradient"), got.unwrap(), want.unwrap());
    }
    drop(data);
    // Inference, as a loaded model runs (weights without gradients): layer by layer, the
    // weights packed on the first pass and reused, the same kernels on the same panels.
    let model = Model::from_varmap(&varmap, ModelMeta::untrained()).unwrap();
    // A trained model's weights are cut from the varmap's autograd: with a link back to the
    // variables, the network would run the training path here, not the packed one.
    assert!(model.tensors().values().all(|t| !t.track_op()), "weights that take no gradient");
    let frozen = model.net;
    let first = frozen.features(&x, None).unwrap();
    assert_close("frozen features", &first, &f_stock);
    let values = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    assert_eq!(values(&first), values(&f_fast), "the training path's numbers, bit for bit");
    let again = frozen.clone().features(&x, None).unwrap();
    assert_eq!(values(&again), values(&first), "packed once, the same every frame");
}

#[test]
fn a_saved_model_reloads_to_identical_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.safetensors");
    let mut model = untrained(3);
    model.meta.heads.steering.trained = true;
    model.meta.heads.steering.epochs = 12;
    model.save(&path).unwrap();
    let loaded = Model::load(&path).unwrap();
    assert_eq!(loaded.meta, model.meta);
    let x = random_batch(3);
    let (a, _) = model.net.forward(&x, false).unwrap();
    let (b, _) = loaded.net.forward(&x, false).unwrap();
    assert_eq!(a.to_vec1::<f32>().unwrap(), b.to_vec1::<f32>().unwrap());
}

fn load_err(path: &Path) -> String {
    Model::load(path).unwrap_err().to_string()
}

#[test]
fn corrupt_foreign_and_mismatched_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.safetensors");
    untrained(1).save(&path).unwrap();
    let good = std::fs::read(&path).unwrap();

    std::fs::write(&path, &good[..good.len() / 2]).unwrap();
    let e = load_err(&path);
    assert!(e.contains("m.safetensors") && e.contains("not a safetensors file"), "{e}");
    std::fs::write(&path, b"garbage").unwrap();
    assert!(load_err(&path).contains("not a safetensors file"));

    // A foreign safetensors file (no pitwall metadata).
    let t = Tensor::zeros((2, 2), DType::F32, &Device::Cpu).unwrap();
    candle_core::safetensors::save(&std::collections::HashMap::from([("dense.weight", t)]), &path)
        .unwrap();
    let e = load_err(&path);
    assert!(e.contains("without pitwall metadata") && e.contains("dense.weight"), "{e}");

    // Right metadata, wrong tensors.
    let meta = serde_json::to_string(&ModelMeta::untrained()).unwrap();
    let write = |tensors: Vec<(&str, Vec<usize>)>, meta: &str| {
        let bufs: Vec<(String, Vec<usize>, Vec<u8>)> = tensors
            .into_iter()
            .map(|(n, s)| (n.to_owned(), s.clone(), vec![0u8; s.iter().product::<usize>() * 4]))
            .collect();
        let views: Vec<_> = bufs
            .iter()
            .map(|(n, s, b)| {
                (
                    n.clone(),
                    safetensors::tensor::TensorView::new(safetensors::Dtype::F32, s.clone(), b)
                        .unwrap(),
                )
            })
            .collect();
        let bytes = safetensors::serialize(
            views,
            Some([(METADATA_KEY.to_owned(), meta.to_owned())].into()),
        )
        .unwrap();
        std::fs::write(&path, bytes).unwrap();
    };
    let mut vars: Vec<(String, Vec<usize>)> = variables();
    vars[0].1 = vec![24, 3, 3, 3];
    write(vars.iter().map(|(n, s)| (n.as_str(), s.clone())).collect(), &meta);
    let e = load_err(&path);
    assert!(
        e.contains("`backbone.conv1.weight` has shape [24, 3, 3, 3]; PilotNet needs [24, 3, 5, 5]"),
        "{e}"
    );
    let vars = variables();
    write(vars[1..].iter().map(|(n, s)| (n.as_str(), s.clone())).collect(), &meta);
    assert!(load_err(&path).contains("tensor `backbone.conv1.weight` is missing"));
    let mut with_extra: Vec<(&str, Vec<usize>)> =
        vars.iter().map(|(n, s)| (n.as_str(), s.clone())).collect();
    with_extra.push(("speed.fc1.weight", vec![1]));
    write(with_extra, &meta);
    assert!(load_err(&path).contains("unexpected tensors: speed.fc1.weight"));
    let all: Vec<(&str, Vec<usize>)> = vars.iter().map(|(n, s)| (n.as_str(), s.clone())).collect();
    write(all.clone(), &meta.replace("\"crop_top\":60", "\"crop_top\":150"));
    let e = load_err(&path);
    assert!(e.contains("`preprocess`: crop rows 150..135"), "{e}");
    write(all.clone(), &meta.replace("\"format_version\":1", "\"format_version\":9"));
    assert!(load_err(&path).contains("`format_version` 9"));
    write(all, &meta.replace("\"trained\":false", "\"trainde\":false"));
    assert!(load_err(&path).contains("bad pitwall metadata: unknown field `trainde`"));
    let missing = dir.path().join("none.safetensors");
    assert!(load_err(&missing).contains("none.safetensors"));
}

#[test]
fn a_steering_only_model_takes_throttle_from_the_cruise_control() {
    let mut model = untrained(5);
    model.meta.heads.steering.trained = true;
    let jpeg = pitwall::sim::camera::encode_jpeg(&vec![90u8; 320 * 160 * 3], 320, 160);
    let mut policy = Policy::new(model.clone(), 30.0);
    let slow = policy.decide_jpeg(0, 0.0, &jpeg, 10.0).unwrap();
    assert_eq!(slow.prediction.throttle, None);
    assert!(slow.controls.throttle > 0.5 && slow.controls.brake == 0.0, "{slow:?}");
    let fast = policy.decide_jpeg(1, 0.1, &jpeg, 50.0).unwrap();
    assert!(fast.controls.throttle == 0.0 && fast.controls.brake > 0.0, "{fast:?}");
    assert_eq!(fast.controls.steering, fast.prediction.steering);

    model.meta.heads.throttle.trained = true;
    let mut two_heads = Policy::new(model, 30.0);
    let d = two_heads.decide_jpeg(0, 0.0, &jpeg, 50.0).unwrap();
    let t = d.prediction.throttle.expect("a trained throttle head predicts");
    assert_eq!((d.controls.throttle, d.controls.brake), (t, 0.0), "the model drives the throttle");
}

#[test]
fn the_pilot_thread_answers_frames_and_hot_reloads_without_stopping() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.safetensors"), dir.path().join("b.safetensors"));
    untrained(1).save(&a).unwrap();
    untrained(2).save(&b).unwrap();
    std::fs::write(dir.path().join("bad.safetensors"), b"not a model").unwrap();
    let (tx, events) = std::sync::mpsc::channel();
    let pilot = pitwall::model::Pilot::spawn(
        pitwall::model::pilot::load_policy(&a, 30.0).unwrap(),
        Box::new(move |e| drop(tx.send(e))),
    )
    .unwrap();
    let jpeg: std::sync::Arc<[u8]> =
        pitwall::sim::camera::encode_jpeg(&vec![120u8; 320 * 160 * 3], 320, 160);
    let frame = |seq| pitwall::model::PilotFrame {
        seq,
        t: seq as f64 * 0.1,
        jpeg: jpeg.clone(),
        speed_mph: 25.0,
    };
    let steering = |e: PilotEvent, want: u64| match e {
        PilotEvent::Decision { seq, decision, latency_s } => {
            assert_eq!(seq, want);
            assert!(latency_s > 0.0 && latency_s < 5.0, "measured from submission: {latency_s}");
            decision.prediction.steering
        }
        other => panic!("expected a decision, got {other:?}"),
    };
    pilot.submit(frame(0));
    let first = steering(events.recv().unwrap(), 0);
    pilot.reload(b.clone());
    let untrained = pitwall::model::TrainedHeads::default();
    assert_eq!(events.recv().unwrap(), PilotEvent::Loaded { path: b, heads: untrained });
    pilot.submit(frame(1));
    let second = steering(events.recv().unwrap(), 1);
    assert_ne!(first, second, "the new model drives");
    pilot.reload(dir.path().join("bad.safetensors"));
    match events.recv().unwrap() {
        PilotEvent::Failed(message) => assert!(message.contains("bad.safetensors"), "{message}"),
        other => panic!("expected a failure, got {other:?}"),
    }
    pilot.submit(frame(2));
    assert_eq!(steering(events.recv().unwrap(), 2), second, "the old model keeps driving");
    pilot.submit(pitwall::model::PilotFrame {
        jpeg: std::sync::Arc::from(&b"junk"[..]),
        ..frame(3)
    });
    assert!(matches!(events.recv().unwrap(), PilotEvent::Failed(m) if m.contains("frame 3")));
}
