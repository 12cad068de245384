//! The Udacity link as the real Unity simulator drives it: `pitwall serve` with a model
//! answering, and a client that writes like the simulator's websocket-sharp. That client leaves
//! Nagle's algorithm on (its `NoDelay` defaults to false) and sends each telemetry message as
//! 1016-byte fragments, one write each, so every fragment after the first waits for the
//! server to acknowledge the one before. A server whose kernel delays that acknowledgement (up
//! to 40 ms on Linux) stalls every message; this measures whether pitwall's does.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use tungstenite::protocol::WebSocketConfig;
use tungstenite::protocol::frame::Frame;
use tungstenite::protocol::frame::coding::{Data, OpCode};
use tungstenite::{Message, WebSocket};

use crate::link::udacity::wire::{self, Telemetry};
use crate::model::file::{Model, ModelMeta};
use crate::model::pilotnet::PilotNet;

/// websocket-sharp's `WebSocket.FragmentLength`: the payload bytes of each fragment it writes.
pub const FRAGMENT_BYTES: usize = 1016;

/// Round trips before the timed ones.
const WARM_UP: usize = 10;

/// Round-trip times of the Unity-like client against `pitwall serve`.
#[derive(Debug, Clone, Copy)]
pub struct UnityRoundTrip {
    /// Median, telemetry written to steer read, ms.
    pub p50_ms: f64,
    /// 99th percentile.
    pub p99_ms: f64,
}

/// Starts `exe serve` with a seeded model in `dir`, drives it with the Unity-like client sending
/// `jpeg` in every telemetry message, and times `round_trips` round trips.
pub fn measure(
    exe: &Path,
    dir: &Path,
    jpeg: &std::sync::Arc<[u8]>,
    round_trips: usize,
) -> anyhow::Result<UnityRoundTrip> {
    let model_path = dir.join("unity-bench.safetensors");
    let (varmap, _) = PilotNet::seeded(7)?;
    Model::from_varmap(&varmap, ModelMeta::untrained())?.save(&model_path)?;
    // The server is stopped when dropped, whatever the drive returned.
    let server = Server::start(exe, &model_path)?;
    drive(server.addr, jpeg, round_trips)
}

/// A `pitwall serve` child process, killed when dropped.
struct Server {
    child: Child,
    addr: SocketAddr,
}

impl Server {
    fn start(exe: &Path, model: &Path) -> anyhow::Result<Self> {
        let mut child = Command::new(exe)
            .args(["serve", "--listen", "127.0.0.1:0", "--set-speed", "30", "--model"])
            .arg(model)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .with_context(|| format!("cannot start {} serve", exe.display()))?;
        let stderr = child.stderr.take().context("no stderr from pitwall serve")?;
        let mut lines = BufReader::new(stderr).lines();
        // `serve` says "pitwall: listening on ADDR; ..." once it is bound.
        let addr = lines.by_ref().map_while(Result::ok).find_map(|line| {
            let rest = line.strip_prefix("pitwall: listening on ")?;
            rest.split(';').next()?.trim().parse::<SocketAddr>().ok()
        });
        // Keep draining its stderr so the child never blocks on a full pipe.
        std::thread::Builder::new()
            .name("bench-serve-log".into())
            .spawn(move || lines.for_each(drop))?;
        let Some(addr) = addr else {
            let _ = child.kill();
            let status = child.wait()?;
            bail!("pitwall serve exited ({status}) without saying where it listens");
        };
        Ok(Self { child, addr })
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn drive(
    addr: SocketAddr,
    jpeg: &std::sync::Arc<[u8]>,
    round_trips: usize,
) -> anyhow::Result<UnityRoundTrip> {
    let stream = TcpStream::connect(addr)?;
    stream.set_nodelay(false)?;
    stream.set_read_timeout(Some(Duration::from_secs(5)))?;
    // Every frame goes to the socket as soon as it is written: one write per fragment.
    let config = WebSocketConfig::default().write_buffer_size(0);
    let url = format!("ws://{addr}/socket.io/?EIO=4&transport=websocket");
    let (mut ws, _) = tungstenite::client::client_with_config(url, stream, Some(config))
        .map_err(|e| anyhow::anyhow!("websocket handshake with pitwall serve failed: {e}"))?;
    let telemetry =
        Telemetry { steering_deg: 1.0, throttle: 0.3, speed_mph: 30.0, jpeg: jpeg.clone() };
    let message = wire::telemetry(&telemetry);
    let mut times = Vec::with_capacity(round_trips);
    for _ in 0..WARM_UP + round_trips {
        let started = Instant::now();
        send_fragmented(&mut ws, &message)?;
        read_steer(&mut ws)?;
        times.push(started.elapsed().as_secs_f64() * 1e3);
    }
    let _ = ws.close(None);
    let mut times = times.split_off(WARM_UP);
    let p50_ms = super::median(&mut times);
    Ok(UnityRoundTrip { p50_ms, p99_ms: super::percentile(&mut times, 0.99) })
}

/// Writes `text` as websocket-sharp does: a text frame and continuation frames of
/// [`FRAGMENT_BYTES`], each written to the socket on its own.
pub fn send_fragmented<S: Read + Write>(ws: &mut WebSocket<S>, text: &str) -> anyhow::Result<()> {
    let bytes = text.as_bytes();
    let pieces: Vec<&[u8]> = bytes.chunks(FRAGMENT_BYTES).collect();
    for (i, piece) in pieces.iter().enumerate() {
        let opcode = OpCode::Data(if i == 0 { Data::Text } else { Data::Continue });
        let frame = Frame::message(piece.to_vec(), opcode, i + 1 == pieces.len());
        ws.write(Message::Frame(frame))?;
        ws.flush()?;
    }
    Ok(())
}

fn read_steer(ws: &mut WebSocket<TcpStream>) -> anyhow::Result<()> {
    loop {
        if let Message::Text(t) = ws.read()?
            && t.starts_with("42[\"steer\"")
        {
            return Ok(());
        }
    }
}
