//! The Donkey simulator as a [`SimLink`] (`pitwall drive --sim donkey`): pitwall connects to
//! the simulator (127.0.0.1:9091 unless told otherwise) as gym-donkeycar does, answers its
//! scene selection with `--scene` (or the first scene it lists), and answers every telemetry
//! message with a `control` through the external simulators' [`Responder`]: the expert's
//! command or the model's decision. The simulator's numbers may use a comma as the decimal
//! separator ([`wire::fix_comma_decimals`]). Reset sends `reset_car`; the simulator cannot be
//! paused from the protocol. When it goes away the link reconnects every second.

use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use base64::Engine as _;
use serde_json::{Value, json};

use super::wire;
use crate::link::external::{Observation, Responder};
use crate::link::{LinkCommand, LinkEvent, LinkInfo, LinkSink, SimLink};
use crate::sim::car::MPS_PER_MPH;

/// Link settings.
#[derive(Debug, Clone)]
pub struct DonkeyLinkConfig {
    /// The simulator's address, `host:port`.
    pub connect: String,
    /// The scene to load; the first one the simulator lists when `None`.
    pub scene: Option<String>,
    /// Speed cap, mph.
    pub speed_cap_mph: f64,
    /// The model's set speed, mph.
    pub set_speed_mph: f64,
    /// The link's clock.
    pub origin: std::time::Instant,
}

/// The Donkey simulator, connected to by pitwall.
pub struct DonkeyLink {
    responder: Responder,
    reset: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    worker: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for DonkeyLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DonkeyLink").finish_non_exhaustive()
    }
}

impl DonkeyLink {
    /// Starts the "donkey-link" thread, which connects and reconnects.
    pub fn spawn(config: DonkeyLinkConfig, mut sink: LinkSink) -> std::io::Result<Self> {
        sink(LinkEvent::Ready(LinkInfo::camera_only(format!("Donkey sim ({})", config.connect))));
        let responder =
            Responder::spawn(config.speed_cap_mph, config.set_speed_mph, config.origin, sink)?;
        let (reset, stop) = (Arc::new(AtomicBool::new(false)), Arc::new(AtomicBool::new(false)));
        let worker = {
            let (responder, reset, stop) = (responder.clone(), reset.clone(), stop.clone());
            std::thread::Builder::new().name("donkey-link".into()).spawn(move || {
                while !stop.load(Ordering::SeqCst) {
                    match connect(&config.connect) {
                        Ok(stream) => {
                            let scene = config.scene.as_deref();
                            let why = converse(stream, scene, &responder, &reset, &stop);
                            responder.emit(LinkEvent::Disconnected(why));
                        }
                        Err(e) => responder.emit(LinkEvent::Disconnected(format!(
                            "waiting for the Donkey sim at {}: {e}",
                            config.connect
                        ))),
                    }
                    for _ in 0..10 {
                        if stop.load(Ordering::SeqCst) {
                            return;
                        }
                        std::thread::sleep(Duration::from_millis(100));
                    }
                }
            })?
        };
        Ok(Self { responder, reset, stop, worker: Some(worker) })
    }
}

impl Drop for DonkeyLink {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(worker) = self.worker.take() {
            let _ = worker.join();
        }
    }
}

fn connect(addr: &str) -> std::io::Result<TcpStream> {
    let stream = TcpStream::connect(addr)?;
    stream.set_nodelay(true)?;
    stream.set_read_timeout(Some(Duration::from_millis(50)))?;
    Ok(stream)
}

/// Plays the client's side on `stream` until the simulator goes away or `stop` is set;
/// returns why it ended. `stream`'s reads should time out after a few tens of milliseconds,
/// so a reset or a stop is acted on while the simulator is quiet.
pub fn converse<S: Read + Write>(
    mut stream: S,
    scene: Option<&str>,
    responder: &Responder,
    reset: &AtomicBool,
    stop: &AtomicBool,
) -> String {
    let mut pending: Vec<u8> = Vec::new();
    let mut chunk = vec![0u8; 64 * 1024];
    while !stop.load(Ordering::SeqCst) {
        if reset.swap(false, Ordering::SeqCst)
            && send(&mut stream, &json!({ "msg_type": "reset_car" })).is_err()
        {
            return "the connection broke".into();
        }
        match stream.read(&mut chunk) {
            Ok(0) => return "the Donkey sim closed the connection".into(),
            Ok(n) => pending.extend_from_slice(&chunk[..n]),
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => continue,
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) => return format!("the connection broke: {e}"),
        }
        while let Some(end) = pending.iter().position(|&b| b == b'\n') {
            let line: Vec<u8> = pending.drain(..=end).collect();
            let text = String::from_utf8_lossy(&line);
            let text = text.trim();
            if text.len() < 2 {
                continue;
            }
            let reply = match serde_json::from_str::<Value>(&wire::fix_comma_decimals(text)) {
                Ok(message) => answer(&message, scene, responder),
                Err(e) => {
                    responder.emit(LinkEvent::Error(format!("unreadable message skipped: {e}")));
                    None
                }
            };
            if let Some(reply) = reply
                && send(&mut stream, &reply).is_err()
            {
                return "the connection broke".into();
            }
        }
        if pending.len() > wire::MAX_MESSAGE_BYTES {
            return format!(
                "closed: a message of more than {} bytes from the Donkey sim",
                wire::MAX_MESSAGE_BYTES
            );
        }
    }
    "the link stopped".into()
}

/// gym-donkeycar writes its messages back to back, without a newline.
fn send(stream: &mut impl Write, message: &Value) -> std::io::Result<()> {
    stream.write_all(message.to_string().as_bytes())
}

/// What to answer a message with.
fn answer(message: &Value, scene: Option<&str>, responder: &Responder) -> Option<Value> {
    match message.get("msg_type").and_then(Value::as_str)? {
        "scene_selection_ready" => Some(json!({ "msg_type": "get_scene_names" })),
        "scene_names" => {
            let names: Vec<&str> = message
                .get("scene_names")
                .and_then(Value::as_array)
                .map(|list| list.iter().filter_map(Value::as_str).collect())
                .unwrap_or_default();
            let chosen = scene.or_else(|| names.first().copied())?;
            if !names.contains(&chosen) {
                responder.emit(LinkEvent::Error(format!(
                    "the Donkey sim lists no scene {chosen} (it has {})",
                    names.join(", ")
                )));
            }
            Some(json!({ "msg_type": "load_scene", "scene_name": chosen }))
        }
        "car_loaded" => {
            responder.emit(LinkEvent::Connected("Donkey sim: car loaded".into()));
            None
        }
        "telemetry" => {
            let number = |key: &str| message.get(key).and_then(Value::as_f64).unwrap_or(0.0);
            let jpeg = message
                .get("image")
                .and_then(Value::as_str)
                .and_then(|b64| base64::engine::general_purpose::STANDARD.decode(b64).ok())
                .unwrap_or_default();
            let controls = responder.respond(&Observation {
                jpeg: jpeg.into(),
                speed_mph: number("speed") / MPS_PER_MPH,
                // The simulator's steering is normalised like pitwall's: -1..1 of full lock.
                steering_deg: number("steering_angle")
                    * crate::sim::car::CarParams::default().max_steer_deg,
                throttle: number("throttle"),
            });
            // Its throttle runs -1..1, negative braking; numbers go as strings, as
            // gym-donkeycar sends them.
            Some(json!({
                "msg_type": "control",
                "steering": format!("{:.4}", controls.steering),
                "throttle": format!("{:.4}", controls.throttle),
                "brake": format!("{:.4}", controls.brake),
            }))
        }
        _ => None,
    }
}

impl SimLink for DonkeyLink {
    fn send(&mut self, command: LinkCommand) {
        let problem = match self.responder.command(command) {
            None | Some(LinkCommand::AllCameras(_)) => return,
            Some(LinkCommand::ResetCar) => {
                self.reset.store(true, Ordering::SeqCst);
                return;
            }
            Some(LinkCommand::Practice(_)) => {
                "the Donkey sim cannot put the car at a stretch: practice needs the built-in \
                 simulator"
            }
            Some(_) => "the Donkey sim cannot be paused from pitwall",
        };
        self.responder.emit(LinkEvent::Error(problem.into()));
    }
}
