//! The built-in simulator behind the Donkey simulator's protocol (`pitwall sim serve-donkey`):
//! it listens where sdsandbox does (127.0.0.1:9091 unless told otherwise), puts one car on a
//! track per client connection, each on its own thread with its own simulator, and speaks the
//! simulator's side of [`super::wire`], so gym-donkeycar clients and donkeycar's own simulator
//! part drive pitwall's tracks headless.
//!
//! A connection starts at scene selection (`scene_selection_ready`); `get_scene_names` lists
//! the built-in tracks and `load_scene` loads one (by name only: never a path) and answers
//! `car_loaded`. Telemetry then follows at the frame rate, carrying the center camera as a
//! donkeycar camera's 160 x 120 JPEG: paced to the wall clock as the real simulator is, or in
//! lockstep (one frame per `control`, as fast as the client answers). `reset_car` starts the car
//! and its laps over; `exit_scene` goes back to scene selection.

use std::io::{ErrorKind, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use base64::Engine as _;
use serde_json::json;

use super::wire::{self, ClientMessage};
use crate::sim::Controls;
use crate::sim::camera::Renderer;
use crate::sim::camera::donkey::donkey_jpeg;
use crate::sim::simulator::{CameraRequest, SimConfig, Simulator};
use crate::sim::track::Track;

/// When telemetry goes out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    /// Every frame period of the wall clock, as the real simulator sends it.
    Realtime,
    /// One frame per `control` received: as fast as the client answers.
    Lockstep,
}

/// Server settings.
#[derive(Debug, Clone, Copy)]
pub struct DonkeyServerConfig {
    /// Simulator setup: frame rate (the telemetry rate) and speed cap.
    pub sim: SimConfig,
    /// When telemetry goes out.
    pub pacing: Pacing,
}

/// What happened on one connection.
#[derive(Debug, Clone, PartialEq)]
pub enum DonkeyEvent {
    /// A client connected.
    Connected(String),
    /// It loaded a track.
    SceneLoaded(String),
    /// A lap ended.
    Lap {
        /// The client.
        peer: String,
        /// Lap time, seconds.
        time_s: f64,
    },
    /// A message was not understood (the connection goes on).
    BadMessage(String),
    /// The connection ended, and why.
    Closed {
        /// The client.
        peer: String,
        /// Why.
        reason: String,
        /// Telemetry messages sent.
        telemetry: u64,
    },
}

/// Accepts clients on `listener` until `stop` is set, each on its own named thread.
pub fn serve(
    listener: &TcpListener,
    config: DonkeyServerConfig,
    stop: &Arc<AtomicBool>,
    sink: impl Fn(DonkeyEvent) + Send + Sync + Clone + 'static,
) -> std::io::Result<()> {
    listener.set_nonblocking(true)?;
    let mut cars = 0u32;
    while !stop.load(Ordering::SeqCst) {
        match listener.accept() {
            Ok((stream, peer)) => {
                cars += 1;
                let (sink, stop) = (sink.clone(), stop.clone());
                let peer = peer.to_string();
                std::thread::Builder::new().name(format!("donkey-car-{cars}")).spawn(
                    move || {
                        sink(DonkeyEvent::Connected(peer.clone()));
                        let (reason, telemetry) = match prepare(&stream) {
                            Ok(()) => converse(stream, config, &stop, &peer, &sink),
                            Err(e) => (e.to_string(), 0),
                        };
                        sink(DonkeyEvent::Closed { peer, reason, telemetry });
                    },
                )?;
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(20));
            }
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

fn prepare(stream: &TcpStream) -> std::io::Result<()> {
    stream.set_nonblocking(false)?;
    stream.set_nodelay(true)?;
    stream.set_read_timeout(Some(Duration::from_millis(5)))
}

/// A car on a loaded track.
struct Car {
    scene: String,
    sim: Simulator,
    renderer: Renderer,
    controls: Controls,
    /// Wall-clock time of the next frame, when paced to real time.
    next_frame: Instant,
    /// A control arrived since the last telemetry (lockstep).
    answered: bool,
}

impl Car {
    fn new(track: Arc<Track>, config: &DonkeyServerConfig, scene: String) -> Self {
        Self {
            scene,
            sim: Simulator::new(track, config.sim),
            renderer: Renderer::new(),
            controls: Controls::default(),
            next_frame: Instant::now(),
            answered: true,
        }
    }

    /// Runs one frame period under the current command; returns the laps it ended.
    fn advance(&mut self) -> Vec<f64> {
        let mut laps = Vec::new();
        loop {
            if let Some(lap) = self.sim.step(self.controls).lap {
                laps.push(lap.time_s);
            }
            if self.sim.frame_due() {
                return laps;
            }
        }
    }

    fn telemetry(&mut self) -> String {
        let frame = self.sim.frame(&mut self.renderer, CameraRequest::CENTER_JPEG);
        let camera = frame.cameras.center.and_then(|c| c.jpeg).map(|jpeg| donkey_jpeg(&jpeg));
        let image = match camera {
            Some(Ok(jpeg)) => base64::engine::general_purpose::STANDARD.encode(jpeg),
            _ => String::new(),
        };
        let truth = self.sim.truth();
        let car = self.sim.car().state;
        let length = self.sim.track().length();
        let nodes = length.round().max(1.0);
        let (sin, cos) = car.heading.sin_cos();
        wire::line(&json!({
            "msg_type": "telemetry",
            "steering_angle": self.controls.steering,
            "throttle": self.controls.throttle - self.controls.brake,
            "speed": car.speed,
            "image": image,
            "hit": if truth.collision { "wall" } else { "none" },
            "time": frame.t,
            // Unity's axes: x east, y up, z north.
            "pos_x": truth.x,
            "pos_y": 0.0,
            "pos_z": truth.y,
            "vel_x": car.speed * cos,
            "vel_y": 0.0,
            "vel_z": car.speed * sin,
            "yaw": 90.0 - car.heading.to_degrees(),
            "pitch": 0.0,
            "roll": 0.0,
            // Cross-track error, positive right of the centerline.
            "cte": -truth.lateral_offset_m,
            "activeNode": ((truth.s / length) * nodes).floor(),
            "totalNodes": nodes,
            "on_road": i32::from(!truth.off_edge),
            "progress_on_track": truth.lap_progress,
            "lap": truth.lap,
        }))
    }
}

/// Plays the simulator's side on `stream` until the client leaves or `stop` is set; returns
/// why it ended and the telemetry messages sent. `stream`'s reads should time out
/// (`WouldBlock` or `TimedOut`) after a few milliseconds, so telemetry goes out on time.
pub fn converse<S: Read + Write>(
    mut stream: S,
    config: DonkeyServerConfig,
    stop: &AtomicBool,
    peer: &str,
    sink: &impl Fn(DonkeyEvent),
) -> (String, u64) {
    let mut sent = 0u64;
    let mut car: Option<Car> = None;
    let mut buffer = Vec::new();
    let mut chunk = [0u8; 16 * 1024];
    if stream.write_all(wire::scene_selection_ready().as_bytes()).is_err() {
        return ("the connection broke".into(), sent);
    }
    let period = Duration::from_secs_f64(1.0 / f64::from(config.sim.frame_hz.max(1)));
    while !stop.load(Ordering::SeqCst) {
        if let Some(car) = &mut car {
            let due = match config.pacing {
                Pacing::Realtime => Instant::now() >= car.next_frame,
                Pacing::Lockstep => car.answered,
            };
            if due {
                let mut out = String::new();
                if sent > 0 {
                    for time_s in car.advance() {
                        sink(DonkeyEvent::Lap { peer: peer.to_owned(), time_s });
                        out.push_str(&wire::cross_start(time_s));
                    }
                }
                out.push_str(&car.telemetry());
                if stream.write_all(out.as_bytes()).is_err() {
                    return ("the connection broke".into(), sent);
                }
                sent += 1;
                car.answered = false;
                car.next_frame += period;
            }
        }
        match stream.read(&mut chunk) {
            Ok(0) => return ("the client closed the connection".into(), sent),
            Ok(n) => buffer.extend_from_slice(&chunk[..n]),
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => continue,
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) => return (format!("the connection broke: {e}"), sent),
        }
        let messages = match wire::take_messages(&mut buffer) {
            Ok(messages) => messages,
            Err(e) => return (format!("closed: {e}"), sent),
        };
        for message in &messages {
            let reply = match wire::client_message(message) {
                Ok(message) => handle(message, &mut car, &config, peer, sink),
                Err(e) => {
                    sink(DonkeyEvent::BadMessage(format!("{peer}: {e}")));
                    None
                }
            };
            if let Some(reply) = reply
                && stream.write_all(reply.as_bytes()).is_err()
            {
                return ("the connection broke".into(), sent);
            }
        }
    }
    ("the server stopped".into(), sent)
}

/// Applies one message; returns what to answer.
fn handle(
    message: ClientMessage,
    car: &mut Option<Car>,
    config: &DonkeyServerConfig,
    peer: &str,
    sink: &impl Fn(DonkeyEvent),
) -> Option<String> {
    match message {
        ClientMessage::GetSceneNames => Some(wire::scene_names(&Track::builtin_names())),
        // Built-in tracks only: a name from the network never becomes a path to read.
        ClientMessage::LoadScene(name) => match Track::builtin(&name) {
            Ok(track) => {
                sink(DonkeyEvent::SceneLoaded(format!("{peer}: {name}")));
                *car = Some(Car::new(track, config, name));
                Some(wire::car_loaded())
            }
            Err(e) => {
                sink(DonkeyEvent::BadMessage(format!("{peer}: cannot load scene {name}: {e}")));
                Some(wire::scene_selection_ready())
            }
        },
        ClientMessage::Control { steering, throttle, brake } => {
            if let Some(car) = car {
                car.controls = Controls {
                    steering,
                    throttle: throttle.max(0.0),
                    brake: brake.max(-throttle.min(0.0)),
                };
                car.answered = true;
            }
            None
        }
        ClientMessage::ResetCar => {
            if let Some(old) = car.take() {
                *car = Some(Car::new(old.sim.track().clone(), config, old.scene));
            }
            None
        }
        ClientMessage::ExitScene => {
            *car = None;
            Some(wire::scene_selection_ready())
        }
        ClientMessage::Config(_) => None,
        ClientMessage::Unknown(kind) => {
            sink(DonkeyEvent::BadMessage(format!("{peer}: unknown message type {kind}")));
            None
        }
    }
}
