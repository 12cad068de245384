//! What the links to external simulators (the Unity and the Donkey simulators) share: the
//! expert's command or the model's decision for each frame a simulator sends, computed inline
//! on the link's thread (frame in, command out, no UI in between), and the drive screen's
//! commands.
//!
//! Commands from the loop only touch the small shared state; a model to load goes to the
//! "model-loader" thread's inbox, which swaps the loaded policy in. [`Responder::respond`]
//! decodes each image once, outside every lock, and runs inference holding the policy alone,
//! so neither side waits on the other's slow work.
//!
//! External simulators send the center camera only and no ground truth, so frames carry
//! `truth: None`. The speed cap is enforced here by cutting throttle above it.

use std::path::PathBuf;
use std::sync::mpsc::{Sender, channel};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Instant;

use super::{DrivenBy, LinkCommand, LinkEvent, LinkFrame, LinkSink};
use crate::model::pilot::{Policy, load_policy};
use crate::sim::car::MPS_PER_MPH;
use crate::sim::{CameraImage, Cameras, Controls, Frame};

struct State {
    by: DrivenBy,
    expert: Controls,
    hold: super::speed_hold::SpeedHold,
    /// When the previous telemetry arrived, for the speed hold's time step.
    last_t: Option<f64>,
    input_latency_s: Option<f64>,
    set_speed_mph: f64,
    speed_cap_mph: f64,
    seq: u64,
    sink: LinkSink,
}

/// The model the responder drives with, and the set speed it was last given.
struct Loaded {
    policy: Policy,
    set_speed_mph: f64,
}

/// One frame as an external simulator reports it.
#[derive(Debug, Clone)]
pub struct Observation {
    /// The center camera, JPEG.
    pub jpeg: Arc<[u8]>,
    /// Speed, mph.
    pub speed_mph: f64,
    /// Steering the simulator applied, degrees.
    pub steering_deg: f64,
    /// Throttle the simulator applied.
    pub throttle: f64,
}

/// The shared state of a link to an external simulator and its model loader; clones share it.
#[derive(Clone)]
pub struct Responder {
    state: Arc<Mutex<State>>,
    policy: Arc<Mutex<Option<Loaded>>>,
    loader: Sender<PathBuf>,
    origin: Instant,
}

impl Responder {
    /// Starts the model loader; `sink` gets every frame, decision and problem.
    pub fn spawn(
        speed_cap_mph: f64,
        set_speed_mph: f64,
        origin: Instant,
        sink: LinkSink,
    ) -> std::io::Result<Self> {
        let state = Arc::new(Mutex::new(State {
            by: DrivenBy::Expert,
            expert: Controls::default(),
            hold: super::speed_hold::SpeedHold::default(),
            last_t: None,
            input_latency_s: None,
            set_speed_mph,
            speed_cap_mph,
            seq: 0,
            sink,
        }));
        let policy: Arc<Mutex<Option<Loaded>>> = Arc::default();
        let loader = spawn_loader(state.clone(), policy.clone())?;
        Ok(Self { state, policy, loader, origin })
    }

    /// Reports an event.
    pub fn emit(&self, event: LinkEvent) {
        (lock(&self.state).sink)(event);
    }

    /// The command for the frame `observation` reports.
    pub fn respond(&self, observation: &Observation) -> Controls {
        respond(&self.state, &self.policy, self.origin, observation)
    }

    /// Applies the commands every external simulator takes alike; returns the others
    /// (pause, reset, cameras, practice), which depend on the simulator.
    pub fn command(&self, command: LinkCommand) -> Option<LinkCommand> {
        let mut s = lock(&self.state);
        match command {
            LinkCommand::Expert { controls, input_t } => {
                s.expert = controls.clamped();
                if let Some(t) = input_t {
                    s.input_latency_s = Some((self.origin.elapsed().as_secs_f64() - t).max(0.0));
                }
            }
            LinkCommand::DriveBy(by) => s.by = by,
            LinkCommand::LoadModel(path) => {
                if self.loader.send(path).is_err() {
                    (s.sink)(LinkEvent::Error("the model loader has stopped".into()));
                }
            }
            LinkCommand::SetSpeed(mph) => s.set_speed_mph = mph,
            LinkCommand::SpeedCap(mph) => s.speed_cap_mph = mph,
            LinkCommand::HoldSpeed(mph) => s.hold.set(mph),
            other => return Some(other),
        }
        None
    }
}

fn lock<T>(mutex: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    mutex.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Starts the "model-loader" thread: it loads each model sent to it and swaps it in.
fn spawn_loader(
    state: Arc<Mutex<State>>,
    policy: Arc<Mutex<Option<Loaded>>>,
) -> std::io::Result<Sender<PathBuf>> {
    let (tx, rx) = channel::<PathBuf>();
    std::thread::Builder::new().name("model-loader".into()).spawn(move || {
        for path in rx {
            let set_speed_mph = lock(&state).set_speed_mph;
            let event = match load_policy(&path, set_speed_mph) {
                Ok(loaded) => {
                    let heads = loaded.model().meta.heads.trained();
                    *lock(&policy) = Some(Loaded { policy: loaded, set_speed_mph });
                    LinkEvent::ModelLoaded { path, heads }
                }
                Err(e) => LinkEvent::Error(e.to_string()),
            };
            (lock(&state).sink)(event);
        }
    })?;
    Ok(tx)
}

fn respond(
    state: &Mutex<State>,
    policy: &Mutex<Option<Loaded>>,
    origin: Instant,
    telemetry: &Observation,
) -> Controls {
    let t = origin.elapsed().as_secs_f64();
    let (seq, by, expert, dt, set_speed_mph) = {
        let mut s = lock(state);
        s.seq += 1;
        // Every message moves the hold's clock on, so a hold after the model drove starts afresh.
        let dt = crate::sim::car::frame_step_s(&mut s.last_t, t);
        (s.seq, s.by, s.expert, dt, s.set_speed_mph)
    };
    let center = decode(&telemetry.jpeg);
    let mut report = Vec::new();
    let decided = match (by, center.as_ref(), lock(policy).as_mut()) {
        (DrivenBy::Pilot, Some(image), Some(loaded)) => {
            if loaded.set_speed_mph != set_speed_mph {
                loaded.policy.set_speed(set_speed_mph);
                loaded.set_speed_mph = set_speed_mph;
            }
            let rgb = (image.width, image.height, &image.rgb[..]);
            Some(match loaded.policy.decide_rgb(seq, t, rgb, telemetry.speed_mph) {
                Ok(decision) => {
                    let latency_s = origin.elapsed().as_secs_f64() - t;
                    report.push(LinkEvent::Decision { seq, decision, latency_s });
                    decision.controls
                }
                Err(e) => {
                    report.push(LinkEvent::Error(format!("{e}; braking")));
                    Controls { brake: 1.0, ..Controls::default() }
                }
            })
        }
        (DrivenBy::Pilot, None, Some(_)) => {
            report.push(LinkEvent::Error(format!("frame {seq}: not a readable JPEG; braking")));
            Some(Controls { brake: 1.0, ..Controls::default() })
        }
        _ => None,
    };
    let mut s = lock(state);
    let mut controls = decided.unwrap_or_else(|| {
        // The Unity car's dynamics are unknown here: the built-in car's feed-forward with the
        // PI loop on the measured speed, as the pilot's cruise control does.
        let car = crate::sim::car::CarParams::default();
        s.hold.apply(&car, expert, telemetry.speed_mph * MPS_PER_MPH, dt)
    });
    if telemetry.speed_mph > s.speed_cap_mph {
        controls.throttle = 0.0;
    }
    let frame = Frame {
        t,
        seq,
        cameras: Cameras { center, left: None, right: None },
        speed_mph: telemetry.speed_mph,
        steering_deg: telemetry.steering_deg,
        throttle: telemetry.throttle,
        truth: None,
    };
    let link_frame = LinkFrame {
        frame,
        executed: controls,
        by,
        laps: Vec::new(),
        incidents: Vec::new(),
        practice_tries: Vec::new(),
        current_lap: None,
        input_latency_s: s.input_latency_s.take(),
    };
    for event in report {
        (s.sink)(event);
    }
    (s.sink)(LinkEvent::Frame(Box::new(link_frame)));
    controls
}

fn decode(jpeg: &Arc<[u8]>) -> Option<CameraImage> {
    let rgb = image::load_from_memory_with_format(jpeg, image::ImageFormat::Jpeg).ok()?.to_rgb8();
    Some(CameraImage {
        width: rgb.width(),
        height: rgb.height(),
        rgb: Arc::from(rgb.into_raw()),
        jpeg: Some(jpeg.clone()),
        // The sender's own JPEG comes with the image; its quality is not needed.
        jpeg_quality: crate::sim::camera::JPEG_QUALITY,
    })
}
