//! The built-in simulator as a Udacity-protocol client (`pitwall sim connect`): it connects to
//! a `drive.py`-style server the way the Unity sim's websocket-sharp does (straight to
//! WebSocket, path `/socket.io/?EIO=4&transport=websocket`, no Origin, no extensions), emits
//! telemetry with N4 string values and the center camera as base64 JPEG on open and after
//! every `steer` or `manual`, pings every 25 s, and reconnects when the server goes away.
//!
//! It runs in lockstep: each `steer` applies the command for one frame period (0.1 s) of
//! simulation, then the next telemetry goes out, so a model server is tested as fast as it
//! answers (or paced to real time with `realtime`).

use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use tungstenite::protocol::{Role, WebSocketConfig};
use tungstenite::{Message, WebSocket};

use super::wire::{self, Packet, Telemetry};
use crate::sim::Controls;
use crate::sim::camera::Renderer;
use crate::sim::race::LapRecord;
use crate::sim::simulator::{CameraRequest, SimConfig, Simulator};
use crate::sim::track::Track;

/// The path the Unity client asks for.
pub const UNITY_PATH: &str = "/socket.io/?EIO=4&transport=websocket";

/// Largest message or frame taken from a server: its messages are `steer` and `manual` packets
/// of well under a kilobyte, so anything near this is not a `drive.py` server.
pub const MAX_SERVER_MESSAGE_BYTES: usize = 64 << 10;

fn websocket_config() -> WebSocketConfig {
    WebSocketConfig::default()
        .max_message_size(Some(MAX_SERVER_MESSAGE_BYTES))
        .max_frame_size(Some(MAX_SERVER_MESSAGE_BYTES))
}

/// Client settings.
#[derive(Debug, Clone)]
pub struct ClientConfig {
    /// `ws://host:port` with an optional path (default [`UNITY_PATH`]).
    pub url: String,
    /// The track to drive.
    pub track: Arc<Track>,
    /// Simulator setup (speed cap).
    pub sim: SimConfig,
    /// Stop after sending this many telemetry messages.
    pub max_telemetry: Option<u64>,
    /// Pace simulation to the wall clock.
    pub realtime: bool,
    /// Reconnect when the server goes away (as the Unity sim does).
    pub reconnect: bool,
}

/// What the client reports.
#[derive(Debug, Clone, PartialEq)]
pub enum ClientEvent {
    /// Connected to the server.
    Connected,
    /// A command arrived and was applied.
    Steer(Controls),
    /// The connection ended; the reason.
    Disconnected(String),
}

/// What a client run did.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct ClientReport {
    /// Telemetry messages sent.
    pub telemetry: u64,
    /// `steer` messages applied.
    pub steers: u64,
    /// Connections made.
    pub connections: u32,
    /// Simulated seconds.
    pub sim_s: f64,
    /// Laps completed.
    pub laps: Vec<LapRecord>,
}

struct Drive {
    sim: Simulator,
    renderer: Renderer,
    controls: Controls,
    started: Instant,
    realtime: bool,
}

impl Drive {
    /// Runs one frame period with the current command and returns the telemetry of the frame.
    fn advance(&mut self) -> String {
        loop {
            self.sim.step(self.controls);
            if self.sim.frame_due() {
                break;
            }
        }
        if self.realtime {
            let ahead = self.sim.time() - self.started.elapsed().as_secs_f64();
            if ahead > 0.0 {
                std::thread::sleep(Duration::from_secs_f64(ahead));
            }
        }
        self.telemetry()
    }

    fn telemetry(&mut self) -> String {
        let frame = self.sim.frame(&mut self.renderer, CameraRequest::CENTER_JPEG);
        let jpeg = frame.cameras.center.and_then(|c| c.jpeg).unwrap_or_else(|| Arc::from(&[][..]));
        wire::telemetry(&Telemetry {
            steering_deg: frame.steering_deg,
            throttle: frame.throttle,
            speed_mph: frame.speed_mph,
            jpeg,
        })
    }
}

/// Connects and drives until `stop` is set, the telemetry budget is spent, or (without
/// `reconnect`) the server goes away.
pub fn run_client(
    config: &ClientConfig,
    stop: &AtomicBool,
    mut sink: impl FnMut(ClientEvent),
) -> Result<ClientReport, String> {
    let (addr, url) = resolve(&config.url)?;
    let mut drive = Drive {
        sim: Simulator::new(config.track.clone(), config.sim),
        renderer: Renderer::new(),
        controls: Controls::default(),
        started: Instant::now(),
        realtime: config.realtime,
    };
    let mut report = ClientReport::default();
    while !stop.load(Ordering::SeqCst) && !budget_spent(config, &report) {
        match connect(&addr, &url) {
            Ok(mut ws) => {
                report.connections += 1;
                sink(ClientEvent::Connected);
                let reason = session(&mut ws, config, stop, &mut drive, &mut report, &mut sink);
                let _ = ws.close(None);
                let _ = ws.flush();
                sink(ClientEvent::Disconnected(reason));
            }
            Err(e) if report.connections == 0 && !config.reconnect => return Err(e),
            Err(e) => sink(ClientEvent::Disconnected(e)),
        }
        if !config.reconnect {
            break;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    report.sim_s = drive.sim.time();
    report.laps = drive.sim.race().laps().to_vec();
    Ok(report)
}

fn budget_spent(config: &ClientConfig, report: &ClientReport) -> bool {
    config.max_telemetry.is_some_and(|n| report.telemetry >= n)
}

fn resolve(url: &str) -> Result<(String, String), String> {
    let rest =
        url.strip_prefix("ws://").ok_or_else(|| format!("{url}: only ws:// URLs are supported"))?;
    let (host, path) = match rest.find('/') {
        Some(i) => (&rest[..i], &rest[i..]),
        None => (rest, UNITY_PATH),
    };
    let host = if host.contains(':') { host.to_owned() } else { format!("{host}:4567") };
    Ok((host.clone(), format!("ws://{host}{path}")))
}

fn connect(addr: &str, url: &str) -> Result<WebSocket<TcpStream>, String> {
    let stream = TcpStream::connect(addr).map_err(|e| format!("cannot connect to {addr}: {e}"))?;
    stream.set_nodelay(true).map_err(|e| e.to_string())?;
    let (ws, _) = tungstenite::client::client_with_config(url, stream, Some(websocket_config()))
        .map_err(|e| format!("handshake with {url}: {e}"))?;
    ws.get_ref().set_read_timeout(Some(Duration::from_millis(100))).map_err(|e| e.to_string())?;
    Ok(ws)
}

/// Drives `track` for whatever a server sends on `stream`, an upgraded connection, and returns
/// why the conversation ended: what the client does with any bytes a server sends, without a
/// socket (the fuzz harness of [`crate::fuzzing`]).
pub fn drive_stream<S: Read + Write>(stream: S, track: Arc<Track>, sim: SimConfig) -> String {
    let config = ClientConfig {
        url: String::new(),
        track: track.clone(),
        sim,
        max_telemetry: None,
        realtime: false,
        reconnect: false,
    };
    let mut drive = Drive {
        sim: Simulator::new(track, sim),
        renderer: Renderer::new(),
        controls: Controls::default(),
        started: Instant::now(),
        realtime: false,
    };
    let mut ws = WebSocket::from_raw_socket(stream, Role::Client, Some(websocket_config()));
    let stop = AtomicBool::new(false);
    session(&mut ws, &config, &stop, &mut drive, &mut ClientReport::default(), &mut |_| {})
}

fn session<S: Read + Write>(
    ws: &mut WebSocket<S>,
    config: &ClientConfig,
    stop: &AtomicBool,
    drive: &mut Drive,
    report: &mut ClientReport,
    sink: &mut impl FnMut(ClientEvent),
) -> String {
    let emit = |ws: &mut WebSocket<S>, text: String, report: &mut ClientReport| {
        report.telemetry += 1;
        ws.send(Message::text(text))
    };
    // The WebSocket open fires the first telemetry (the Engine.IO open packet fires another).
    let first = drive.telemetry();
    if emit(ws, first, report).is_err() {
        return "the connection broke".into();
    }
    let mut last_ping = Instant::now();
    let _ = ws.send(Message::text("2"));
    loop {
        if stop.load(Ordering::SeqCst) {
            return "stopped".into();
        }
        if budget_spent(config, report) {
            return "telemetry budget spent".into();
        }
        if last_ping.elapsed() >= Duration::from_secs(25) {
            last_ping = Instant::now();
            if ws.send(Message::text("2")).is_err() {
                return "the connection broke".into();
            }
        }
        let text = match ws.read() {
            Ok(Message::Text(t)) => t,
            Ok(Message::Close(_)) => return "closed by the server".into(),
            Ok(_) => continue,
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                continue;
            }
            Err(e) => return format!("connection error: {e}"),
        };
        let reply = match wire::parse(text.as_str()) {
            Ok(Packet::Open(_)) => Some(drive.telemetry()),
            Ok(Packet::Ping(payload)) => {
                if ws.send(Message::text(wire::pong(&payload))).is_err() {
                    return "the connection broke".into();
                }
                None
            }
            Ok(Packet::Steer(controls)) => {
                drive.controls = controls;
                report.steers += 1;
                sink(ClientEvent::Steer(controls));
                Some(drive.advance())
            }
            Ok(Packet::Manual) => Some(drive.advance()),
            Ok(Packet::Close) => return "closed by the server".into(),
            // Like the Unity client: anything else is ignored.
            _ => None,
        };
        if let Some(t) = reply
            && emit(ws, t, report).is_err()
        {
            return "the connection broke".into();
        }
    }
}
