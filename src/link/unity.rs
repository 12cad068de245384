//! The Unity simulator as a [`SimLink`]: pitwall's Socket.IO server ([`UdacityServer`]) answers
//! each telemetry message through the external simulators' [`Responder`]: the expert's
//! command or, when the model drives, the model's decision, computed on the server thread.
//!
//! The Unity sim cannot be paused or reset from the protocol, so those commands are reported
//! as unavailable.

use std::net::SocketAddr;
use std::time::Instant;

use super::external::{Observation, Responder};
use super::udacity::{self, ServerConfig, Telemetry, UdacityServer};
use super::{LinkCommand, LinkEvent, LinkInfo, LinkSink, SimLink};

/// The Unity simulator, connected through pitwall's server.
pub struct UnityLink {
    responder: Responder,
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
        sink(LinkEvent::Ready(LinkInfo::camera_only(format!("Unity ({listen})"))));
        let responder = Responder::spawn(speed_cap_mph, set_speed_mph, origin, sink)?;
        let answering = responder.clone();
        let answer = move |t: &Telemetry| {
            answering.respond(&Observation {
                jpeg: t.jpeg.clone(),
                speed_mph: t.speed_mph,
                steering_deg: t.steering_deg,
                throttle: t.throttle,
            })
        };
        let reporting = responder.clone();
        let on_event = move |e: udacity::ServerEvent| {
            let event = match e {
                udacity::ServerEvent::Listening(a) => {
                    LinkEvent::Disconnected(format!("waiting for the Unity sim on {a}"))
                }
                udacity::ServerEvent::Connected(a) => {
                    LinkEvent::Connected(format!("Unity sim at {a}"))
                }
                udacity::ServerEvent::Disconnected(why) => LinkEvent::Disconnected(why),
                udacity::ServerEvent::Watchdog => {
                    LinkEvent::Error("telemetry stopped; asked the sim to resume".into())
                }
                udacity::ServerEvent::Manual => LinkEvent::Error(
                    "the Unity sim is in manual mode (driven in its own window)".into(),
                ),
                udacity::ServerEvent::Garbage(why) => {
                    LinkEvent::Error(format!("unreadable message skipped: {why}"))
                }
                udacity::ServerEvent::Telemetry { .. } => return,
            };
            reporting.emit(event);
        };
        let config = ServerConfig { listen, ..ServerConfig::default() };
        let server = UdacityServer::spawn(config, Box::new(answer), Box::new(on_event))?;
        Ok(Self { responder, server })
    }

    /// The bound address (useful with port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.server.local_addr()
    }
}

impl SimLink for UnityLink {
    fn send(&mut self, command: LinkCommand) {
        let problem = match self.responder.command(command) {
            None | Some(LinkCommand::AllCameras(_)) => return,
            Some(LinkCommand::Practice(_)) => {
                "the Unity sim cannot put the car back: practice needs the built-in simulator"
            }
            Some(_) => "the Unity sim cannot be paused or reset from pitwall",
        };
        self.responder.emit(LinkEvent::Error(problem.into()));
    }
}
