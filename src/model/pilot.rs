//! Driving with a model: [`Policy`] turns one camera frame (and the speed) into `Controls`;
//! [`Pilot`] runs a policy on its own thread for live links, answering each frame it is given
//! and swapping in a new model file without stopping (hot reload); [`ModelDriver`] lets the
//! built-in simulator's headless runner drive with a policy.
//!
//! A model whose throttle head is untrained steers only: throttle and brake come from a cruise
//! control holding the set speed, as in the method's constant-speed runs. A model with a
//! trained throttle head drives both (no brake: the method's throttle is 0..1).

use std::path::PathBuf;
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::Instant;

use super::file::{Model, ModelError};
use super::pilotnet::HeadKind;
use super::preprocess::{Input, PreprocessError, Preprocessor, batch_tensor};
use crate::sim::camera::donkey::{DONKEY_FRAME, donkey_jpeg};
use crate::sim::car::{CarParams, CruiseControl, MPS_PER_MPH};
use crate::sim::run::Driver;
use crate::sim::{Controls, Frame, Simulator};

/// What the network said about one frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Prediction {
    /// Steering, clamped to -1..1.
    pub steering: f64,
    /// Throttle, 0..1, when the throttle head is trained.
    pub throttle: Option<f64>,
}

/// A prediction and the command made of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// The network output.
    pub prediction: Prediction,
    /// What to send to the simulator.
    pub controls: Controls,
}

/// Why a frame got no decision.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// The frame could not be preprocessed.
    #[error("frame {seq}: {error}")]
    Frame {
        /// Frame number.
        seq: u64,
        /// What was wrong with it.
        error: PreprocessError,
    },
    /// The frame had no center camera image.
    #[error("frame {0} has no center camera image")]
    NoImage(u64),
    /// Inference failed.
    #[error("inference: {0}")]
    Tensor(#[from] candle_core::Error),
}

/// A model plus the state that turns its outputs into commands.
#[derive(Debug)]
pub struct Policy {
    model: Model,
    preprocess: Preprocessor,
    cruise: CruiseControl,
    car: CarParams,
    set_speed_mph: f64,
    last_t: Option<f64>,
}

impl Policy {
    /// A policy holding `set_speed_mph` when the model steers only.
    pub fn new(model: Model, set_speed_mph: f64) -> Self {
        Self {
            preprocess: Preprocessor::new(model.meta.preprocess),
            model,
            cruise: CruiseControl::default(),
            car: CarParams::default(),
            set_speed_mph,
            last_t: None,
        }
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Changes the cruise control's set speed.
    pub fn set_speed(&mut self, mph: f64) {
        self.set_speed_mph = mph;
    }

    /// Replaces the model, keeping the speed state.
    pub fn replace_model(&mut self, model: Model) {
        self.preprocess = Preprocessor::new(model.meta.preprocess);
        self.model = model;
    }

    /// Runs the network on one preprocessed frame.
    pub fn predict(&self, input: &Input) -> Result<Prediction, candle_core::Error> {
        let with_throttle = self.model.meta.trained(HeadKind::Throttle);
        let x = batch_tensor([input])?;
        let (steering, throttle) = self.model.net.forward(&x, with_throttle)?;
        let steering = f64::from(steering.to_vec1::<f32>()?[0]).clamp(-1.0, 1.0);
        let throttle = match throttle {
            Some(t) => Some(f64::from(t.to_vec1::<f32>()?[0]).clamp(0.0, 1.0)),
            None => None,
        };
        Ok(Prediction { steering, throttle })
    }

    /// Decides on a frame taken at time `t` (seconds) at `speed_mph`, from JPEG bytes.
    pub fn decide_jpeg(
        &mut self,
        seq: u64,
        t: f64,
        jpeg: &[u8],
        speed_mph: f64,
    ) -> Result<Decision, PolicyError> {
        let input =
            self.preprocess.jpeg(jpeg).map_err(|error| PolicyError::Frame { seq, error })?;
        self.decide(t, &input, speed_mph)
    }

    /// The same from raw RGB.
    pub fn decide_rgb(
        &mut self,
        seq: u64,
        t: f64,
        (width, height, rgb): (u32, u32, &[u8]),
        speed_mph: f64,
    ) -> Result<Decision, PolicyError> {
        let input = self
            .preprocess
            .rgb(width, height, rgb)
            .map_err(|error| PolicyError::Frame { seq, error })?;
        self.decide(t, &input, speed_mph)
    }

    /// Decides on a built-in simulator frame from its center camera: its JPEG, or raw RGB seen
    /// as its JPEG would show it ([`Preprocessor::rgb_as_recorded`]). A model trained on
    /// donkeycar frames (160 x 120) gets the frame as a donkeycar camera's ([`donkey_jpeg`]),
    /// exactly as a tub recorded on the built-in simulator holds it.
    pub fn decide_frame(&mut self, frame: &Frame) -> Result<Decision, PolicyError> {
        let image = frame.cameras.center.as_ref().ok_or(PolicyError::NoImage(frame.seq))?;
        let spec = self.model.meta.preprocess;
        if (spec.frame_width, spec.frame_height) == DONKEY_FRAME
            && (image.width, image.height) != DONKEY_FRAME
        {
            let jpeg = image.jpeg.clone().unwrap_or_else(|| {
                let (width, height, quality) = (image.width, image.height, image.jpeg_quality);
                crate::sim::camera::encode_jpeg_at(&image.rgb, width, height, quality)
            });
            let frame_error = |e: image::ImageError| PolicyError::Frame {
                seq: frame.seq,
                error: PreprocessError::Decode(e.to_string()),
            };
            let donkey = donkey_jpeg(&jpeg).map_err(frame_error)?;
            return self.decide_jpeg(frame.seq, frame.t, &donkey, frame.speed_mph);
        }
        if let Some(jpeg) = &image.jpeg {
            return self.decide_jpeg(frame.seq, frame.t, jpeg, frame.speed_mph);
        }
        let input = self
            .preprocess
            .rgb_as_recorded(image.width, image.height, &image.rgb, image.jpeg_quality)
            .map_err(|error| PolicyError::Frame { seq: frame.seq, error })?;
        self.decide(frame.t, &input, frame.speed_mph)
    }

    fn decide(&mut self, t: f64, input: &Input, speed_mph: f64) -> Result<Decision, PolicyError> {
        let prediction = self.predict(input)?;
        let dt = crate::sim::car::frame_step_s(&mut self.last_t, t);
        let controls = match prediction.throttle {
            Some(throttle) => Controls { steering: prediction.steering, throttle, brake: 0.0 },
            None => self.cruise.update_from_speed(
                &self.car,
                speed_mph * MPS_PER_MPH,
                self.set_speed_mph * MPS_PER_MPH,
                prediction.steering,
                dt,
            ),
        };
        Ok(Decision { prediction, controls })
    }
}

/// Drives the built-in simulator's headless runner with a policy: a decision per frame, held
/// until the next. A frame that cannot be decided on brakes, and the error is kept.
#[derive(Debug)]
pub struct ModelDriver {
    policy: Policy,
    held: Controls,
    /// Errors, in frame order.
    pub errors: Vec<String>,
}

impl ModelDriver {
    /// A driver for `policy`.
    pub fn new(policy: Policy) -> Self {
        Self { policy, held: Controls::default(), errors: Vec::new() }
    }
}

impl Driver for ModelDriver {
    fn control(&mut self, _sim: &Simulator, frame: Option<&Frame>) -> Controls {
        let Some(frame) = frame else { return self.held };
        self.held = match self.policy.decide_frame(frame) {
            Ok(d) => d.controls,
            Err(e) => {
                self.errors.push(e.to_string());
                Controls { steering: 0.0, throttle: 0.0, brake: 1.0 }
            }
        };
        self.held
    }

    fn sees_frames(&self) -> bool {
        true
    }
}

/// A frame for the pilot thread.
#[derive(Debug, Clone)]
pub struct PilotFrame {
    /// Frame number, echoed in the answer.
    pub seq: u64,
    /// Time of the frame, seconds.
    pub t: f64,
    /// The center camera's JPEG bytes.
    pub jpeg: Arc<[u8]>,
    /// Speed, mph.
    pub speed_mph: f64,
}

/// What the pilot thread reports.
#[derive(Debug, Clone, PartialEq)]
pub enum PilotEvent {
    /// A frame was decided on.
    Decision {
        /// The frame.
        seq: u64,
        /// The decision.
        decision: Decision,
        /// From submission to decision, seconds (queueing, preprocessing, inference).
        latency_s: f64,
    },
    /// A new model is driving.
    Loaded {
        /// Its file.
        path: PathBuf,
        /// Its trained heads.
        heads: crate::model::file::TrainedHeads,
    },
    /// A frame or a reload failed; the pilot keeps going with the model it had.
    Failed(String),
}

/// Where the pilot thread reports to.
pub type PilotSink = Box<dyn FnMut(PilotEvent) + Send>;

#[derive(Default)]
struct Mailbox {
    /// Only the newest frame matters to a control loop; an older unanswered one is replaced.
    frame: Option<(PilotFrame, Instant)>,
    reload: Option<PathBuf>,
    set_speed: Option<f64>,
    stop: bool,
}

/// A policy on its own named thread.
pub struct Pilot {
    mailbox: Arc<(Mutex<Mailbox>, Condvar)>,
    worker: Option<JoinHandle<()>>,
}

/// The pilot thread: answers frames, reloads and set-speed changes from `mailbox` until told
/// to stop.
fn serve(mailbox: &(Mutex<Mailbox>, Condvar), policy: &mut Policy, sink: &mut PilotSink) {
    let (lock, wake) = mailbox;
    loop {
        let (frame, reload, speed) = {
            let mut m = lock.lock().unwrap_or_else(PoisonError::into_inner);
            while !m.stop && m.frame.is_none() && m.reload.is_none() && m.set_speed.is_none() {
                m = wake.wait(m).unwrap_or_else(PoisonError::into_inner);
            }
            if m.stop {
                return;
            }
            (m.frame.take(), m.reload.take(), m.set_speed.take())
        };
        if let Some(mph) = speed {
            policy.set_speed(mph);
        }
        if let Some(path) = reload {
            match Model::load(&path) {
                Ok(model) => {
                    let heads = model.meta.heads.trained();
                    policy.replace_model(model);
                    sink(PilotEvent::Loaded { path, heads });
                }
                Err(e) => {
                    sink(PilotEvent::Failed(format!("reload kept the old model: {e}")));
                }
            }
        }
        if let Some((f, queued)) = frame {
            match policy.decide_jpeg(f.seq, f.t, &f.jpeg, f.speed_mph) {
                Ok(decision) => sink(PilotEvent::Decision {
                    seq: f.seq,
                    decision,
                    latency_s: queued.elapsed().as_secs_f64(),
                }),
                Err(e) => sink(PilotEvent::Failed(e.to_string())),
            }
        }
    }
}

impl std::fmt::Debug for Pilot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pilot").finish_non_exhaustive()
    }
}

impl Pilot {
    /// Starts the thread.
    pub fn spawn(mut policy: Policy, mut sink: PilotSink) -> std::io::Result<Self> {
        let mailbox: Arc<(Mutex<Mailbox>, Condvar)> = Arc::default();
        let shared = mailbox.clone();
        // Started by the drive screen's simulator thread, it keeps that thread's cap.
        let worker = crate::threads::spawn_keeping_cores("pilot", move || {
            serve(&shared, &mut policy, &mut sink);
        })?;
        Ok(Self { mailbox, worker: Some(worker) })
    }

    fn post(&self, f: impl FnOnce(&mut Mailbox)) {
        let (lock, wake) = &*self.mailbox;
        f(&mut lock.lock().unwrap_or_else(PoisonError::into_inner));
        wake.notify_one();
    }

    /// Gives the pilot a frame; an older frame it has not started on is dropped.
    pub fn submit(&self, frame: PilotFrame) {
        self.post(|m| m.frame = Some((frame, Instant::now())));
    }

    /// Loads another model file on the pilot thread; frames keep being answered by the old
    /// model until the new one has loaded, and a bad file leaves the old one driving.
    pub fn reload(&self, path: PathBuf) {
        self.post(|m| m.reload = Some(path));
    }

    /// Changes the set speed of the cruise control (steering-only models).
    pub fn set_speed(&self, mph: f64) {
        self.post(|m| m.set_speed = Some(mph));
    }
}

impl Drop for Pilot {
    fn drop(&mut self) {
        self.post(|m| m.stop = true);
        if let Some(worker) = self.worker.take() {
            let _ = worker.join();
        }
    }
}

/// Loads a model and wraps it in a policy.
pub fn load_policy(path: &std::path::Path, set_speed_mph: f64) -> Result<Policy, ModelError> {
    Ok(Policy::new(Model::load(path)?, set_speed_mph))
}
