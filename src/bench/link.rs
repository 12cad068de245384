//! Link benchmark: telemetry round trips over loopback between a Unity-like client and
//! pitwall's server with a trivial policy (a constant steer): from the client sending a real
//! ~22 kB telemetry message to it holding the steer, which covers both transports and the
//! server's parse, decode of the base64 image, reply and send.

use std::net::SocketAddr;
use std::time::Instant;

use tungstenite::Message;

use crate::link::udacity::wire::{self, Telemetry};
use crate::link::udacity::{ServerConfig, UdacityServer};
use crate::sim::Controls;

/// Median and 99th percentile of `round_trips` round trips (ms) and sustained messages per
/// second on one chain.
pub fn run(jpeg: std::sync::Arc<[u8]>, round_trips: usize) -> Option<(f64, f64, f64)> {
    let config =
        ServerConfig { listen: SocketAddr::from(([127, 0, 0, 1], 0)), ..ServerConfig::default() };
    let constant = |_: &Telemetry| Controls { steering: 0.1, throttle: 0.3, brake: 0.0 };
    let server = UdacityServer::spawn(config, Box::new(constant), Box::new(drop)).ok()?;
    let url = format!("ws://{}/socket.io/?EIO=4&transport=websocket", server.local_addr());
    let (mut ws, _) = tungstenite::connect(url).ok()?;
    let message =
        wire::telemetry(&Telemetry { steering_deg: 1.0, throttle: 0.3, speed_mph: 30.0, jpeg });
    let read_steer = |ws: &mut tungstenite::WebSocket<_>| -> Option<()> {
        loop {
            if let Message::Text(t) = ws.read().ok()?
                && t.starts_with("42[\"steer\"")
            {
                return Some(());
            }
        }
    };
    let mut times = Vec::with_capacity(round_trips);
    let started = Instant::now();
    for _ in 0..round_trips + 20 {
        let t = Instant::now();
        ws.send(Message::text(message.clone())).ok()?;
        read_steer(&mut ws)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let rate = times.len() as f64 / started.elapsed().as_secs_f64();
    let mut times = times.split_off(20);
    Some((super::median(&mut times), super::percentile(&mut times, 0.99), rate))
}
