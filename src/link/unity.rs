//! The Unity simulator as a [`SimLink`]: pitwall's Socket.IO server ([`UdacityServer`]) answers
//! each telemetry message with the expert's command or, when the model drives, the model's
//! decision, computed inline on the server thread (telemetry in, steer out, no UI in between).
//!
//! The Unity sim sends the center camera only and no ground truth, so frames carry
//! `truth: None`; it cannot be paused or reset from the protocol, so those commands are
//! reported as unavailable. The speed cap is enforced here by cutting throttle above it.

use std::net::SocketAddr;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Instant;

use super::udacity::{self, ServerConfig, Telemetry, UdacityServer};
use super::{Driver, LinkCommand, LinkEvent, LinkFrame, LinkInfo, LinkSink, SimLink};
use crate::model::pilot::{Policy, load_policy};
use crate::sim::car::MPS_PER_MPH;
use crate::sim::{CameraImage, Cameras, Controls, Frame};

struct State {
    by: Driver,
    expert: Controls,
    hold: super::speed_hold::SpeedHold,
    /// When the previous telemetry arrived, for the speed hold's time step.
    last_t: Option<f64>,
    input_latency_s: Option<f64>,
    policy: Option<Policy>,
    set_speed_mph: f64,
    speed_cap_mph: f64,
    seq: u64,
    sink: LinkSink,
}

/// The Unity simulator, connected through pitwall's server.
pub struct UnityLink {
    state: Arc<Mutex<State>>,
    origin: Instant,
    server: UdacityServer,
}

impl std::fmt::Debug for UnityLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("UnityLink").finish_non_exhaustive()
    }
}

impl UnityLink {
    /// Listens on `listen` (127.0.0.1:4567 unless told otherwise) for the Unity sim.
    pub fn spawn(
        listen: SocketAddr,
        speed_cap_mph: f64,
        set_speed_mph: f64,
        origin: Instant,
        mut sink: LinkSink,
    ) -> std::io::Result<Self> {
        sink(LinkEvent::Ready(LinkInfo {
            name: format!("Unity ({listen})"),
            truth: false,
            controls_sim: false,
            cameras: "center only, no ground truth",
            side_cameras: false,
            lap_length_m: None,
        }));
        let state = Arc::new(Mutex::new(State {
            by: Driver::Expert,
            expert: Controls::default(),
            hold: super::speed_hold::SpeedHold::default(),
            last_t: None,
            input_latency_s: None,
            policy: None,
            set_speed_mph,
            speed_cap_mph,
            seq: 0,
            sink,
        }));
        let responder_state = state.clone();
        let responder = move |t: &Telemetry| respond(&responder_state, origin, t);
        let events_state = state.clone();
        let on_event = move |e: udacity::LinkEvent| {
            let event = match e {
                udacity::LinkEvent::Listening(a) => {
                    LinkEvent::Disconnected(format!("waiting for the Unity sim on {a}"))
                }
                udacity::LinkEvent::Connected(a) => {
                    LinkEvent::Connected(format!("Unity sim at {a}"))
                }
                udacity::LinkEvent::Disconnected(why) => LinkEvent::Disconnected(why),
                udacity::LinkEvent::Watchdog => {
                    LinkEvent::Error("telemetry stopped; asked the sim to resume".into())
                }
                udacity::LinkEvent::Manual => LinkEvent::Error(
                    "the Unity sim is in manual mode (driven in its own window)".into(),
                ),
                udacity::LinkEvent::Garbage(why) => {
                    LinkEvent::Error(format!("unreadable message skipped: {why}"))
                }
                udacity::LinkEvent::Telemetry { .. } => return,
            };
            (lock(&events_state).sink)(event);
        };
        let config = ServerConfig { listen, ..ServerConfig::default() };
        let server = UdacityServer::spawn(config, Box::new(responder), Box::new(on_event))?;
        Ok(Self { state, origin, server })
    }

    /// The bound address (useful with port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.server.local_addr()
    }
}

fn lock(state: &Mutex<State>) -> std::sync::MutexGuard<'_, State> {
    state.lock().unwrap_or_else(PoisonError::into_inner)
}

fn respond(state: &Mutex<State>, origin: Instant, telemetry: &Telemetry) -> Controls {
    let t = origin.elapsed().as_secs_f64();
    let mut s = lock(state);
    s.seq += 1;
    let seq = s.seq;
    // Every message moves the hold's clock on, so a hold after the model drove starts afresh.
    let dt = crate::sim::car::frame_step_s(&mut s.last_t, t);
    let mut controls = if let (Driver::Pilot, Some(policy)) = (s.by, s.policy.as_mut()) {
        match policy.decide_jpeg(seq, t, &telemetry.jpeg, telemetry.speed_mph) {
            Ok(decision) => {
                (s.sink)(LinkEvent::Decision {
                    seq,
                    decision,
                    latency_s: origin.elapsed().as_secs_f64() - t,
                });
                decision.controls
            }
            Err(e) => {
                (s.sink)(LinkEvent::Error(format!("{e}; braking")));
                Controls { brake: 1.0, ..Controls::default() }
            }
        }
    } else {
        let expert = s.expert;
        // The Unity car's dynamics are unknown here: the built-in car's feed-forward with the
        // PI loop on the measured speed, as the pilot's cruise control does.
        let car = crate::sim::car::CarParams::default();
        s.hold.apply(&car, expert, telemetry.speed_mph * MPS_PER_MPH, dt)
    };
    if telemetry.speed_mph > s.speed_cap_mph {
        controls.throttle = 0.0;
    }
    let center = decode(&telemetry.jpeg);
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
        by: s.by,
        laps: Vec::new(),
        current_lap: None,
        input_latency_s: s.input_latency_s.take(),
    };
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
    })
}

impl SimLink for UnityLink {
    fn send(&mut self, command: LinkCommand) {
        let mut s = lock(&self.state);
        match command {
            LinkCommand::Expert { controls, input_t } => {
                s.expert = controls.clamped();
                if let Some(t) = input_t {
                    s.input_latency_s = Some((self.origin.elapsed().as_secs_f64() - t).max(0.0));
                }
            }
            LinkCommand::DriveBy(by) => s.by = by,
            LinkCommand::LoadModel(path) => match load_policy(&path, s.set_speed_mph) {
                Ok(policy) => {
                    let heads = super::embedded::heads_of(&policy.model().meta);
                    s.policy = Some(policy);
                    (s.sink)(LinkEvent::ModelLoaded { path, heads });
                }
                Err(e) => (s.sink)(LinkEvent::Error(e.to_string())),
            },
            LinkCommand::SetSpeed(mph) => {
                s.set_speed_mph = mph;
                if let Some(p) = s.policy.as_mut() {
                    p.set_speed(mph);
                }
            }
            LinkCommand::SpeedCap(mph) => s.speed_cap_mph = mph,
            LinkCommand::HoldSpeed(mph) => s.hold.set(mph),
            LinkCommand::Pause(_) | LinkCommand::ResetCar => {
                (s.sink)(LinkEvent::Error(
                    "the Unity sim cannot be paused or reset from pitwall".into(),
                ));
            }
            // The Unity sim only ever sends the center camera.
            LinkCommand::AllCameras(_) => {}
        }
    }
}
