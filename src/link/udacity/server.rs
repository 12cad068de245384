//! The server the Unity simulator connects to (it is the client; we listen on 4567, as
//! `drive.py` does). Blocking tungstenite on named threads: one accepts, one serves the
//! current simulator connection. A new connection replaces the old one (the sim opens a fresh
//! connection each time autonomous mode is entered, often leaving the old one half-dead).
//!
//! Per connection: the Engine.IO open packet with a string `sid`, then `40` (harmless to a
//! client that never sends its own `40`, expected by one that does); `2` is answered with `3`;
//! every telemetry gets exactly one `steer`, null telemetry a `manual`; when telemetry stops
//! for [`ServerConfig::watchdog`], a `manual` restarts a chain. Only text frames are sent.
//! Messages over [`ServerConfig::max_message_bytes`] close that connection; unreadable ones are
//! reported and skipped. Nothing a client sends can panic the server.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use tungstenite::protocol::WebSocketConfig;
use tungstenite::{Message, WebSocket};

use super::quick_ack::QuickAckStream;
use super::wire::{self, Packet, Telemetry};
use crate::sim::Controls;

/// Server settings.
#[derive(Debug, Clone)]
pub struct ServerConfig {
    /// Where to listen; 127.0.0.1:4567 by default (the sim connects to IPv4 127.0.0.1).
    pub listen: SocketAddr,
    /// Send `steer` values as JSON numbers (Term 2 sims) instead of strings (Term 1).
    pub numeric_json: bool,
    /// Largest message accepted (a telemetry message is about 22 kB).
    pub max_message_bytes: usize,
    /// Silence after which a `manual` restarts the telemetry loop.
    pub watchdog: Duration,
}

impl Default for ServerConfig {
    fn default() -> Self {
        Self {
            listen: SocketAddr::from(([127, 0, 0, 1], 4567)),
            numeric_json: false,
            max_message_bytes: 1 << 20,
            watchdog: Duration::from_secs(1),
        }
    }
}

/// Whoever answers telemetry (a model, a fixed policy, the drive screen's expert input).
pub trait Responder: Send {
    /// The command for this telemetry.
    fn respond(&mut self, telemetry: &Telemetry) -> Controls;
}

impl<F: FnMut(&Telemetry) -> Controls + Send> Responder for F {
    fn respond(&mut self, telemetry: &Telemetry) -> Controls {
        self(telemetry)
    }
}

/// What the server reports.
#[derive(Debug, Clone, PartialEq)]
pub enum ServerEvent {
    /// Listening on this address.
    Listening(SocketAddr),
    /// A simulator connected.
    Connected(SocketAddr),
    /// Telemetry arrived and was answered.
    Telemetry {
        /// The telemetry.
        telemetry: Box<Telemetry>,
        /// The command sent back.
        controls: Controls,
        /// From the message being read to the steer being written.
        latency_s: f64,
    },
    /// The user is driving the sim by hand (null telemetry).
    Manual,
    /// Telemetry stopped; a `manual` was sent to restart it.
    Watchdog,
    /// The simulator disconnected, or was replaced by a new connection.
    Disconnected(String),
    /// Something unreadable arrived; it was skipped.
    Garbage(String),
}

/// Where the server reports to.
pub type ServerSink = Box<dyn FnMut(ServerEvent) + Send>;

/// A running server.
pub struct UdacityServer {
    local_addr: SocketAddr,
    stop: Arc<AtomicBool>,
    acceptor: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for UdacityServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("UdacityServer")
            .field("local_addr", &self.local_addr)
            .finish_non_exhaustive()
    }
}

struct Shared {
    config: ServerConfig,
    responder: Mutex<Box<dyn Responder>>,
    sink: Mutex<ServerSink>,
    /// Incremented per accepted connection; a connection whose number is not the latest ends.
    generation: AtomicU64,
    stop: Arc<AtomicBool>,
}

impl Shared {
    fn report(&self, event: ServerEvent) {
        (self.sink.lock().unwrap_or_else(PoisonError::into_inner))(event);
    }
}

impl UdacityServer {
    /// Binds and starts serving.
    pub fn spawn(
        config: ServerConfig,
        responder: Box<dyn Responder>,
        sink: ServerSink,
    ) -> std::io::Result<Self> {
        let listener = TcpListener::bind(config.listen)?;
        listener.set_nonblocking(true)?;
        let local_addr = listener.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let shared = Arc::new(Shared {
            config,
            responder: Mutex::new(responder),
            sink: Mutex::new(sink),
            generation: AtomicU64::new(0),
            stop: stop.clone(),
        });
        shared.report(ServerEvent::Listening(local_addr));
        let acceptor = std::thread::Builder::new()
            .name("udacity-accept".into())
            .spawn(move || accept_loop(&listener, &shared))?;
        Ok(Self { local_addr, stop, acceptor: Some(acceptor) })
    }

    /// The bound address (useful with port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }
}

impl Drop for UdacityServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(a) = self.acceptor.take() {
            let _ = a.join();
        }
    }
}

/// How often blocked reads wake to check the watchdog, replacement and shutdown.
const POLL: Duration = Duration::from_millis(50);

fn accept_loop(listener: &TcpListener, shared: &Arc<Shared>) {
    let mut workers: Vec<JoinHandle<()>> = Vec::new();
    while !shared.stop.load(Ordering::SeqCst) {
        match listener.accept() {
            Ok((stream, peer)) => {
                let generation = shared.generation.fetch_add(1, Ordering::SeqCst) + 1;
                let shared = shared.clone();
                let spawned = std::thread::Builder::new()
                    .name("udacity-conn".into())
                    .spawn(move || serve(stream, peer, generation, &shared));
                if let Ok(handle) = spawned {
                    workers.push(handle);
                }
                workers.retain(|w| !w.is_finished());
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::thread::sleep(POLL),
            Err(_) => std::thread::sleep(POLL),
        }
    }
    for w in workers {
        let _ = w.join();
    }
}

fn serve(stream: TcpStream, peer: SocketAddr, generation: u64, shared: &Shared) {
    let reason = match tcp_handshake(stream, shared) {
        Ok(ws) => {
            shared.report(ServerEvent::Connected(peer));
            converse(ws, generation, shared)
        }
        Err(reason) => reason,
    };
    shared.report(ServerEvent::Disconnected(format!("{peer}: {reason}")));
}

fn tcp_handshake(stream: TcpStream, shared: &Shared) -> Result<WebSocket<QuickAckStream>, String> {
    stream.set_nonblocking(false).map_err(|e| e.to_string())?;
    stream.set_nodelay(true).map_err(|e| e.to_string())?;
    // A client that connects and says nothing must not hold the thread forever.
    stream.set_read_timeout(Some(Duration::from_secs(5))).map_err(|e| e.to_string())?;
    // The Unity sim writes with Nagle's algorithm on: acknowledge at once (see `quick_ack`).
    let ws = handshake(QuickAckStream::new(stream), shared)?;
    ws.get_ref().get_ref().set_read_timeout(Some(POLL)).map_err(|e| e.to_string())?;
    Ok(ws)
}

/// The WebSocket upgrade and the Engine.IO and Socket.IO greetings, over any byte stream.
fn handshake<S: Read + Write>(stream: S, shared: &Shared) -> Result<WebSocket<S>, String> {
    let config = WebSocketConfig::default()
        .max_message_size(Some(shared.config.max_message_bytes))
        .max_frame_size(Some(shared.config.max_message_bytes));
    // Any path and query is accepted; no subprotocol or extension is offered.
    let mut ws = tungstenite::accept_with_config(stream, Some(config))
        .map_err(|e| format!("WebSocket handshake failed: {e}"))?;
    let sid = format!("{:016x}{:016x}", crate::recording::clock::now_unix_ms(), std::process::id());
    send(&mut ws, wire::open_packet(&sid)).map_err(|e| e.to_string())?;
    send(&mut ws, wire::CONNECT.to_owned()).map_err(|e| e.to_string())?;
    Ok(ws)
}

/// Serves one connection until it ends, then closes it; the reason it ended.
fn converse<S: Read + Write>(mut ws: WebSocket<S>, generation: u64, shared: &Shared) -> String {
    let reason = session(&mut ws, generation, shared);
    let _ = ws.close(None);
    let _ = ws.flush();
    reason
}

/// Serves `stream` as one simulator connection with `responder` answering, and returns why it
/// ended: what the server does with whatever bytes a client sends, without a socket (the fuzz
/// harness of [`crate::fuzzing`]).
pub fn serve_stream<S: Read + Write>(
    stream: S,
    config: ServerConfig,
    responder: Box<dyn Responder>,
) -> String {
    let shared = Shared {
        config,
        responder: Mutex::new(responder),
        sink: Mutex::new(Box::new(|_| {})),
        generation: AtomicU64::new(1),
        stop: Arc::new(AtomicBool::new(false)),
    };
    match handshake(stream, &shared) {
        Ok(ws) => converse(ws, 1, &shared),
        Err(reason) => reason,
    }
}

fn send<S: Read + Write>(ws: &mut WebSocket<S>, text: String) -> tungstenite::Result<()> {
    ws.send(Message::text(text))
}

fn session<S: Read + Write>(ws: &mut WebSocket<S>, generation: u64, shared: &Shared) -> String {
    let mut last_heard = Instant::now();
    loop {
        if shared.stop.load(Ordering::SeqCst) {
            return "the server stopped".into();
        }
        if shared.generation.load(Ordering::SeqCst) != generation {
            return "replaced by a new simulator connection".into();
        }
        let message = match ws.read() {
            Ok(m) => m,
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                if last_heard.elapsed() >= shared.config.watchdog {
                    // Every chain died (a missed reply, a paused sim): start a new one.
                    if send(ws, wire::MANUAL.to_owned()).is_err() {
                        return "the connection broke".into();
                    }
                    shared.report(ServerEvent::Watchdog);
                    last_heard = Instant::now();
                }
                continue;
            }
            Err(tungstenite::Error::Capacity(e)) => {
                return format!("message too large ({e}); connection closed");
            }
            Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed) => {
                return "closed by the simulator".into();
            }
            Err(e) => return format!("connection error: {e}"),
        };
        let received = Instant::now();
        let text = match message {
            Message::Text(t) => t,
            Message::Close(_) => return "closed by the simulator".into(),
            Message::Binary(_) => {
                shared.report(ServerEvent::Garbage(
                    "a binary frame (the sim sends text only)".into(),
                ));
                continue;
            }
            Message::Ping(_) | Message::Pong(_) | Message::Frame(_) => continue,
        };
        let reply = match wire::parse(text.as_str()) {
            Ok(Packet::Ping(payload)) => Some(wire::pong(&payload)),
            Ok(Packet::Telemetry(telemetry)) => {
                last_heard = received;
                let controls = shared
                    .responder
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .respond(&telemetry);
                let sent = send(ws, wire::steer(controls, shared.config.numeric_json));
                if sent.is_err() {
                    return "the connection broke".into();
                }
                let latency_s = received.elapsed().as_secs_f64();
                shared.report(ServerEvent::Telemetry { telemetry, controls, latency_s });
                None
            }
            Ok(Packet::ManualTelemetry) => {
                last_heard = received;
                shared.report(ServerEvent::Manual);
                Some(wire::MANUAL.to_owned())
            }
            Ok(Packet::Close | Packet::Disconnect) => return "the simulator quit".into(),
            Ok(_) => None,
            Err(e) => {
                let shown: String = text.chars().take(60).collect();
                shared.report(ServerEvent::Garbage(format!("{e}: {shown:?}")));
                None
            }
        };
        if let Some(reply) = reply
            && send(ws, reply).is_err()
        {
            return "the connection broke".into();
        }
    }
}
