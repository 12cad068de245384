//! The trainer's contracts on small real sessions: the frozen backbone stays bit-identical in
//! stage 2, the merged model equals its stages, edits change the data set, the split holds out
//! whole stretches, seeds reproduce, cancel stops at a batch.

mod common;

use std::sync::atomic::{AtomicBool, Ordering};

use pitwall::model::preprocess::batch_tensor;
use pitwall::model::{Model, PreprocessSpec};
use pitwall::recording::{Edit, FrameRange, Labels, Session};
use pitwall::train::{Augment, Dataset, DatasetConfig, Stage, TrainConfig, TrainEvent, train};

fn session(frames: u64) -> (tempfile::TempDir, Session) {
    let dir = tempfile::tempdir().unwrap();
    common::write_session(dir.path(), frames);
    let s = Session::open(dir.path()).unwrap();
    (dir, s)
}

fn dataset(s: &Session, config: &DatasetConfig) -> Dataset {
    Dataset::build(std::slice::from_ref(s), config, PreprocessSpec::default())
}

fn quick(stage: Stage) -> TrainConfig {
    TrainConfig {
        stage,
        epochs: 2,
        batch: 16,
        lr: 1e-3,
        seed: 4,
        augment: Augment::default(),
        ..TrainConfig::default()
    }
}

fn tensors(m: &Model, prefix: &str) -> Vec<(String, Vec<f32>)> {
    let mut v: Vec<_> = m
        .tensors()
        .iter()
        .filter(|(k, _)| k.starts_with(prefix))
        .map(|(k, t)| (k.clone(), t.flatten_all().unwrap().to_vec1::<f32>().unwrap()))
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

#[test]
fn stage_two_leaves_the_backbone_bit_identical_and_the_merge_equals_the_stages() {
    let (_dir, s) = session(40);
    let config =
        DatasetConfig { stretch_frames: 10, val_fraction: 0.5, ..DatasetConfig::default() };
    let data = dataset(&s, &config);
    assert!(!data.train.is_empty() && !data.val.is_empty());
    let never = AtomicBool::new(false);
    let (steering_model, r1) = train(None, &data, &quick(Stage::Steering), &never, |_| {}).unwrap();
    assert!(
        steering_model.meta.heads.steering.trained && !steering_model.meta.heads.throttle.trained
    );
    assert_eq!(r1.stages.len(), 1);
    let (throttle_model, _) =
        train(Some(&steering_model), &data, &quick(Stage::Throttle), &never, |_| {}).unwrap();
    for prefix in ["backbone.", "steering."] {
        assert_eq!(
            tensors(&throttle_model, prefix),
            tensors(&steering_model, prefix),
            "{prefix} is frozen"
        );
    }
    assert_ne!(tensors(&throttle_model, "throttle."), tensors(&steering_model, "throttle."));
    assert!(throttle_model.meta.heads.throttle.trained);

    let (both, report) = train(None, &data, &quick(Stage::Both), &never, |_| {}).unwrap();
    assert_eq!(report.stages.len(), 2);
    let x = batch_tensor(data.val.iter().map(|s| &s.input)).unwrap();
    let out = |m: &Model| {
        let (s, t) = m.net.forward(&x, true).unwrap();
        (s.to_vec1::<f32>().unwrap(), t.unwrap().to_vec1::<f32>().unwrap())
    };
    assert_eq!(out(&both).0, out(&steering_model).0, "merged steering = the steering stage's");
    assert_eq!(out(&both).1, out(&throttle_model).1, "merged throttle = the throttle stage's");
    let sessions = &both.meta.training.as_ref().unwrap().sessions;
    assert_eq!(sessions[0].frames, 40 - 6, "every frame but the 6 the model drove");
}

#[test]
fn the_same_seed_gives_the_same_losses_and_cancel_stops_at_a_batch() {
    let (_dir, s) = session(30);
    let data = dataset(&s, &DatasetConfig { stretch_frames: 10, ..DatasetConfig::default() });
    assert!(!data.val.is_empty(), "even a short session holds a stretch out");
    let never = AtomicBool::new(false);
    let losses = |seed: u64| {
        let mut seen = Vec::new();
        let config = TrainConfig { seed, ..quick(Stage::Steering) };
        train(None, &data, &config, &never, |e| {
            if let TrainEvent::Batch { loss, .. } = e {
                seen.push(loss);
            }
        })
        .unwrap();
        seen
    };
    let a = losses(4);
    assert_eq!(a, losses(4));
    assert_ne!(a, losses(5));

    let cancel = AtomicBool::new(false);
    let mut batches = 0;
    let (_, report) = train(None, &data, &quick(Stage::Both), &cancel, |e| {
        if matches!(e, TrainEvent::Batch { .. }) {
            batches += 1;
            cancel.store(true, Ordering::SeqCst);
        }
    })
    .unwrap();
    assert!(report.cancelled);
    assert_eq!(batches, 1, "nothing runs after the cancelled batch");
    assert_eq!(report.stages.len(), 1);
}

/// Head, epoch, training and validation loss of each epoch.
type Epochs = Vec<(String, u32, f64, Option<f64>)>;

/// The epochs' losses and the final weights of a run.
fn run_losses(
    data: &Dataset,
    config: &TrainConfig,
    cancel_after_epoch: Option<(pitwall::model::HeadKind, u32)>,
) -> (Epochs, Model, bool) {
    let cancel = AtomicBool::new(false);
    let mut epochs = Vec::new();
    let (model, report) = train(None, data, config, &cancel, |e| {
        if let TrainEvent::Epoch(e) = e {
            epochs.push((e.head.name().to_owned(), e.epoch, e.train_loss, e.val_loss));
            if cancel_after_epoch == Some((e.head, e.epoch)) {
                cancel.store(true, Ordering::SeqCst);
            }
        }
    })
    .unwrap();
    (epochs, model, report.cancelled)
}

#[test]
fn a_cancelled_run_resumes_from_its_checkpoint_and_ends_as_the_uninterrupted_run() {
    use pitwall::model::HeadKind;
    let (_dir, s) = session(30);
    let data = dataset(&s, &DatasetConfig { stretch_frames: 10, ..DatasetConfig::default() });
    let ckdir = tempfile::tempdir().unwrap();
    let checkpoint = ckdir.path().join("m.checkpoint.safetensors");
    let config =
        TrainConfig { epochs: 3, checkpoint: Some(checkpoint.clone()), ..quick(Stage::Both) };
    let (straight, straight_model, cancelled) = run_losses(&data, &config, None);
    assert!(!cancelled);
    assert_eq!(straight.len(), 6, "3 steering and 3 throttle epochs");
    assert!(!checkpoint.exists(), "a completed run removes its checkpoint");

    // Stopped after steering epoch 2: the checkpoint holds that epoch's end.
    let (first, _, cancelled) = run_losses(&data, &config, Some((HeadKind::Steering, 2)));
    assert!(cancelled);
    assert_eq!(first, straight[..2]);
    assert!(checkpoint.exists());
    let (rest, resumed_model, cancelled) =
        run_losses(&data, &TrainConfig { resume: true, ..config.clone() }, None);
    assert!(!cancelled);
    assert_eq!(rest, straight[2..], "the resumed run's epochs are the uninterrupted run's");
    for prefix in ["backbone.", "steering.", "throttle."] {
        assert_eq!(tensors(&resumed_model, prefix), tensors(&straight_model, prefix), "{prefix}");
    }

    // Stopped between the stages: stage 2 starts fresh from the saved stage 1.
    let (_, _, _) = run_losses(&data, &config, Some((HeadKind::Steering, 3)));
    let (rest, resumed_model, _) =
        run_losses(&data, &TrainConfig { resume: true, ..config.clone() }, None);
    assert_eq!(rest, straight[3..]);
    assert_eq!(tensors(&resumed_model, "throttle."), tensors(&straight_model, "throttle."));

    // Another run's checkpoint is refused, naming what differs.
    let _ = run_losses(&data, &config, Some((HeadKind::Steering, 1)));
    let other = TrainConfig { batch: 8, resume: true, ..config.clone() };
    let err = train(None, &data, &other, &AtomicBool::new(false), |_| {}).unwrap_err();
    let message = err.to_string();
    assert!(message.contains("m.checkpoint.safetensors") && message.contains("batch"), "{message}");
}

#[test]
fn edits_change_what_the_dataset_yields_and_stretches_stay_whole() {
    let (_dir, mut s) = session(60);
    let config =
        DatasetConfig { stretch_frames: 10, val_fraction: 0.3, ..DatasetConfig::default() };
    let before = dataset(&s, &config);
    // Three cameras for training frames, the center one for validation frames.
    assert_eq!(
        before.train.len() / 3 + before.val.len(),
        60 - 60 / 7 - 1,
        "autonomous frames are left out"
    );
    for stretch in 0..6 {
        let in_val = before.val.iter().filter(|x| x.origin.1 / 10 == stretch).count();
        let in_train = before.train.iter().filter(|x| x.origin.1 / 10 == stretch).count();
        assert!(
            in_val == 0 || in_train == 0,
            "stretch {stretch} is split between train and validation"
        );
    }
    let left = before.train.iter().find(|x| x.camera == 1).unwrap();
    let center = before.train.iter().find(|x| x.camera == 0 && x.origin == left.origin).unwrap();
    assert!(
        (left.steering - (center.steering + 0.2).min(1.0)).abs() < 1e-6,
        "left camera steers back right"
    );

    s.edit(Edit::Delete { range: FrameRange::new(0, 20) }).unwrap();
    s.edit(Edit::Set { range: FrameRange::new(20, 60), labels: Labels::Steering, value: -0.5 })
        .unwrap();
    let after = dataset(&s, &config);
    assert!(
        after.train.iter().chain(&after.val).all(|x| x.origin.1 >= 20),
        "deleted frames are gone"
    );
    assert!(
        after.train.iter().chain(&after.val).filter(|x| x.camera == 0).all(|x| x.steering == -0.5)
    );
    assert_eq!(after.sessions[0].revision, 2);
}

#[test]
fn a_short_run_on_expert_laps_fits_and_beats_the_mean_on_held_out_stretches() {
    // One expert lap of the speedway at 60 mph, center camera, recorded by the real recorder;
    // six epochs of stage 1 at lr 1e-3 with augmentation and dropout. The held-out stretches
    // are ranked by how hard they steer, so they hold a turn: predicting the mean scores about
    // 0.017 there, and the network about 0.0164-0.0167 from epoch 3 (its training loss falls
    // from 0.005 to under 0.0002), measured on the 2-core dev machine.
    use std::ops::ControlFlow;

    use pitwall::recording::{ControlMode, RecordedFrame, Recorder};
    use pitwall::sim::car::MPS_PER_MPH;
    use pitwall::sim::expert::{ExpertConfig, SpeedMode};
    use pitwall::sim::run::{Pacing, RunOptions, run_expert};
    use pitwall::sim::simulator::{CameraRequest, SimConfig};

    let dir = tempfile::tempdir().unwrap();
    let recorder =
        Recorder::create(dir.path(), &common::info(1_797_000_000_000), Box::new(drop)).unwrap();
    let options = RunOptions {
        track: pitwall::sim::track::Track::builtin("speedway").unwrap(),
        sim: SimConfig { speed_cap_mph: 60.0, ..SimConfig::default() },
        expert: ExpertConfig {
            speed: SpeedMode::Cruise { set_mps: 60.0 * MPS_PER_MPH },
            ..ExpertConfig::default()
        },
        laps: 1,
        cameras: CameraRequest::CENTER_JPEG,
        pacing: Pacing::Headless,
    };
    run_expert(&options, |frame, command| {
        recorder.submit(RecordedFrame::from_sim(frame, ControlMode::Manual, command)).unwrap();
        ControlFlow::Continue(())
    });
    recorder.finish().unwrap();
    let session = Session::open(dir.path()).unwrap();
    let data =
        dataset(&session, &DatasetConfig { side_cameras: false, ..DatasetConfig::default() });
    let config = TrainConfig {
        stage: Stage::Steering,
        epochs: 6,
        batch: 100,
        lr: 1e-3,
        seed: 1,
        augment: Augment::default(),
        ..TrainConfig::default()
    };
    let (_, report) = train(None, &data, &config, &AtomicBool::new(false), |_| {}).unwrap();
    let stage = &report.stages[0];
    let baseline = stage.baseline_val_loss.unwrap();
    let (first, last) = (&stage.epochs[0], &stage.epochs[stage.epochs.len() - 1]);
    // The network fits its lap...
    assert!(
        last.train_loss < 0.2 * first.train_loss,
        "training loss {} after {} epochs, {} after the first",
        last.train_loss,
        stage.epochs.len(),
        first.train_loss
    );
    // ...and beats the mean on held-out stretches, which hold a turn as well as straights:
    // one lap of center-camera frames generalises only a little to a turn it did not see.
    assert!(
        stage.best_loss < baseline,
        "validation {} vs predicting the mean {baseline}",
        stage.best_loss
    );
}

#[test]
fn the_split_holds_out_the_stated_share_of_stretches_and_a_limit_takes_a_prefix() {
    let (_dir, s) = session(200);
    for (fraction, held) in [(0.2, 4), (0.1, 2), (0.5, 10), (0.01, 1), (0.99, 19)] {
        let config = DatasetConfig {
            stretch_frames: 10,
            val_fraction: fraction,
            ..DatasetConfig::default()
        };
        let data = dataset(&s, &config);
        let split = &data.sessions[0].split;
        assert_eq!(split.stretches, 20);
        assert_eq!(split.held_out.len(), held, "fraction {fraction}: {split:?}");
        // Every validation sample comes from a held-out stretch, and every frame of one is out
        // of training.
        for v in &data.val {
            assert!(split.held_out.contains(&(v.origin.1 / 10)));
        }
        for t in &data.train {
            assert!(!split.held_out.contains(&(t.origin.1 / 10)));
        }
    }
    let config = DatasetConfig {
        stretch_frames: 10,
        limit: Some(pitwall::train::dataset::Limit::Frames(50)),
        ..DatasetConfig::default()
    };
    let data = dataset(&s, &config);
    assert_eq!(data.sessions[0].split.stretches, 5);
    assert!(data.train.iter().chain(&data.val).all(|x| x.origin.1 < 50));
}
