//! `pitwall serve` (a drive.py drop-in for the Unity sim) and `pitwall sim connect` (the
//! built-in sim as a client of drive.py-style servers).

use std::sync::atomic::AtomicBool;
use std::sync::mpsc::channel;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Instant;

use anyhow::{Context, bail};

use super::{ConnectArgs, ServeArgs};
use crate::link::udacity::client::{ClientConfig, ClientEvent, run_client};
use crate::link::udacity::{ServerConfig, ServerEvent, Telemetry, UdacityServer};
use crate::model::pilot::{Policy, load_policy};
use crate::model::pilotnet::HeadKind;
use crate::recording::{
    ControlMode, RecordedFrame, Recorder, RecorderEvent, SessionDriver, SessionInfo,
};
use crate::sim::Controls;
use crate::sim::simulator::SimConfig;
use crate::sim::track::Track;

pub(super) fn serve(args: &ServeArgs) -> anyhow::Result<()> {
    if !(args.set_speed > 0.0 && args.set_speed <= 150.0) {
        bail!("--set-speed {} is out of range (0 to 150 mph)", args.set_speed);
    }
    let mut policy: Policy = load_policy(&args.model, args.set_speed)?;
    let started = Instant::now();
    let recorder = match &args.record {
        Some(dir) => Some(Recorder::create_synced(
            dir,
            &udacity_session(args, &policy),
            recorder_log(),
            args.sync.policy(),
        )?),
        None => None,
    };
    let recorder = Arc::new(Mutex::new(recorder));
    let recording = recorder.clone();
    let mut seq = 0u64;
    let max = args.max_telemetry;
    let responder = move |t: &Telemetry| -> Controls {
        seq += 1;
        let now = started.elapsed().as_secs_f64();
        let (controls, prediction) = match policy.decide_jpeg(seq, now, &t.jpeg, t.speed_mph) {
            Ok(d) => (d.controls, Some(d.prediction)),
            Err(e) => {
                eprintln!("pitwall: {e}; braking");
                (Controls { steering: 0.0, throttle: 0.0, brake: 1.0 }, None)
            }
        };
        // Messages already in flight when the limit is reached are answered, not recorded.
        let within = max.is_none_or(|n| seq <= n);
        if let Some(r) = recording.lock().unwrap_or_else(PoisonError::into_inner).as_ref()
            && within
        {
            let frame = RecordedFrame {
                t: now,
                jpeg: [Some(t.jpeg.clone()), None, None],
                control: ControlMode::Autonomous,
                model: prediction.map(|p| Controls {
                    steering: p.steering,
                    throttle: p.throttle.unwrap_or(controls.throttle),
                    brake: 0.0,
                }),
                executed: controls,
                speed_mph: t.speed_mph,
                ..RecordedFrame::default()
            };
            // Never hold up the sim for the disk: a full queue drops the frame (and says so).
            if r.try_submit(frame) == Ok(false) {
                eprintln!("pitwall: the recorder is behind; frame {seq} not recorded");
            }
        }
        controls
    };
    let (tx, events) = channel();
    let config = ServerConfig {
        listen: args.listen,
        numeric_json: args.numeric_json,
        ..ServerConfig::default()
    };
    let server =
        UdacityServer::spawn(config, Box::new(responder), Box::new(move |e| drop(tx.send(e))))
            .with_context(|| format!("cannot listen on {}", args.listen))?;
    let mut answered = 0u64;
    let mut manual = false;
    for event in events {
        match event {
            ServerEvent::Listening(addr) => {
                eprintln!("pitwall: listening on {addr}; start the simulator in autonomous mode");
            }
            ServerEvent::Connected(peer) => eprintln!("pitwall: simulator connected from {peer}"),
            ServerEvent::Disconnected(why) => eprintln!("pitwall: simulator disconnected ({why})"),
            ServerEvent::Garbage(what) => eprintln!("pitwall: ignored a bad message: {what}"),
            ServerEvent::Watchdog => eprintln!("pitwall: telemetry stopped; restarting it"),
            ServerEvent::Manual if !manual => {
                manual = true;
                eprintln!("pitwall: the sim is being driven by hand");
            }
            ServerEvent::Manual => {}
            ServerEvent::Telemetry { .. } => {
                manual = false;
                answered += 1;
                if args.max_telemetry.is_some_and(|n| answered >= n) {
                    break;
                }
            }
        }
    }
    drop(server);
    println!("answered {answered} telemetry messages");
    let finished = recorder.lock().unwrap_or_else(PoisonError::into_inner).take();
    if let Some(r) = finished {
        let dir = r.dir().to_owned();
        let status = r.finish()?;
        println!("recorded {} frames in {}", status.frames, dir.display());
    }
    Ok(())
}

/// session.toml of a recording made through the Udacity link: center camera only, no truth.
fn udacity_session(args: &ServeArgs, policy: &Policy) -> SessionInfo {
    let steering_only = !policy.model().meta.trained(HeadKind::Throttle);
    SessionInfo {
        set_speed_mph: steering_only.then_some(args.set_speed),
        model: Some(args.model.display().to_string()),
        ..SessionInfo::udacity(SessionDriver::Model)
    }
}

fn recorder_log() -> crate::recording::writer::EventSink {
    Box::new(|event| {
        if let RecorderEvent::Failed(message) = event {
            eprintln!("pitwall: {message}");
        }
    })
}

pub(super) fn connect(args: &ConnectArgs) -> anyhow::Result<()> {
    if !(1.0..=150.0).contains(&args.max_speed) {
        bail!("--max-speed {} is out of range (1 to 150 mph)", args.max_speed);
    }
    let config = ClientConfig {
        url: args.url.clone(),
        track: Track::resolve(&args.track)?,
        sim: SimConfig { speed_cap_mph: args.max_speed, ..SimConfig::default() },
        max_telemetry: args.frames,
        realtime: args.realtime,
        reconnect: !args.no_reconnect,
    };
    let report = run_client(&config, &AtomicBool::new(false), |e| match e {
        ClientEvent::Connected => eprintln!("pitwall: connected to {}", args.url),
        ClientEvent::Disconnected(why) => eprintln!("pitwall: disconnected ({why})"),
        ClientEvent::Steer(_) => {}
    })
    .map_err(anyhow::Error::msg)?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "{} telemetry sent, {} steers applied, {:.1} s simulated, {} laps, {} connections",
            report.telemetry,
            report.steers,
            report.sim_s,
            report.laps.len(),
            report.connections
        );
    }
    Ok(())
}

/// `pitwall sim serve-donkey`: the built-in simulator behind the Donkey simulator's protocol,
/// until killed; what happens on each connection goes to stderr.
pub(super) fn serve_donkey(args: &super::args::ServeDonkeyArgs) -> anyhow::Result<()> {
    use crate::link::donkey::server::{DonkeyEvent, DonkeyServerConfig, Pacing, serve};
    if !(1.0..=150.0).contains(&args.max_speed) {
        bail!("--max-speed {} is out of range (1 to 150 mph)", args.max_speed);
    }
    let sim =
        SimConfig { speed_cap_mph: args.max_speed, frame_hz: args.rate, ..SimConfig::default() };
    if !sim.physics_hz.is_multiple_of(sim.frame_hz) {
        bail!("--rate {} must divide the physics rate, {} Hz", args.rate, sim.physics_hz);
    }
    let listener = std::net::TcpListener::bind(&args.listen)
        .with_context(|| format!("cannot listen on {}", args.listen))?;
    eprintln!(
        "pitwall: the Donkey simulator protocol listening on {} ({} Hz{})",
        listener.local_addr()?,
        args.rate,
        if args.lockstep { ", lockstep" } else { "" }
    );
    let config = DonkeyServerConfig {
        sim,
        pacing: if args.lockstep { Pacing::Lockstep } else { Pacing::Realtime },
    };
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    serve(&listener, config, &stop, |event| match event {
        DonkeyEvent::Connected(peer) => eprintln!("pitwall: {peer} connected"),
        DonkeyEvent::SceneLoaded(what) => eprintln!("pitwall: {what} loaded"),
        DonkeyEvent::Lap { peer, time_s } => eprintln!("pitwall: {peer}: lap {time_s:.2} s"),
        DonkeyEvent::BadMessage(what) => eprintln!("pitwall: {what}"),
        DonkeyEvent::Closed { peer, reason, telemetry } => {
            eprintln!("pitwall: {peer}: {reason} after {telemetry} telemetry messages");
        }
    })?;
    Ok(())
}
