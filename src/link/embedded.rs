//! The built-in simulator as a [`SimLink`]: a named "sim" thread that steps physics at 100 Hz,
//! paced to the wall clock, and delivers a frame every 0.1 s.
//!
//! Commands arrive on a channel the thread waits on between physics steps, so a command is seen
//! the moment it is sent and applied at the next 10 ms step. When the model drives, each frame
//! goes to the pilot thread and its decision comes back on the same channel; the UI only gets a
//! copy. A frame renders the center camera (JPEG, for display and the model) or, while
//! recording, all three. While a stretch is practised the thread puts the car back at its
//! start after each try, between two physics steps.

use std::path::Path;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::{DrivenBy, LinkCommand, LinkEvent, LinkFrame, LinkInfo, LinkSink, SimLink};
use crate::model::pilot::{Pilot, PilotEvent, PilotFrame, load_policy};
use crate::sim::camera::Renderer;
use crate::sim::practice::{Practice, TryEnd};
use crate::sim::simulator::{CameraRequest, SimConfig, Simulator};
use crate::sim::track::Track;
use crate::sim::{Controls, Frame};

/// Messages into the sim thread: the program's commands and the pilot's answers.
enum Inbox {
    Command(LinkCommand, Instant),
    Pilot(PilotEvent),
    Stop,
}

/// The built-in simulator on its own thread.
pub struct EmbeddedLink {
    tx: Sender<Inbox>,
    worker: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for EmbeddedLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EmbeddedLink").finish_non_exhaustive()
    }
}

/// How the embedded link starts.
#[derive(Debug, Clone)]
pub struct EmbeddedConfig {
    /// The track.
    pub track: Arc<Track>,
    /// Physics, frame rate, speed cap.
    pub sim: SimConfig,
    /// The model's initial set speed, mph.
    pub set_speed_mph: f64,
    /// The clock that `input_t` in [`LinkCommand::Expert`] is measured on.
    pub origin: Instant,
    /// Cores the renderer and the model may use ([`crate::threads::with_cores`]): the drive
    /// screen leaves one to its event loop ([`crate::threads::cores_beside_loop`]).
    pub cores: usize,
}

impl EmbeddedLink {
    /// Starts the "sim" thread; it reports [`LinkEvent::Ready`] first.
    pub fn spawn(config: EmbeddedConfig, mut sink: LinkSink) -> std::io::Result<Self> {
        let (tx, rx) = channel();
        let pilot_tx = tx.clone();
        let worker = std::thread::Builder::new().name("sim".into()).spawn(move || {
            sink(LinkEvent::Ready(LinkInfo::built_in(&config.track)));
            let cores = config.cores;
            crate::threads::with_cores(cores, || SimThread::new(config, sink, pilot_tx).run(&rx));
        })?;
        Ok(Self { tx, worker: Some(worker) })
    }
}

impl SimLink for EmbeddedLink {
    fn send(&mut self, command: LinkCommand) {
        let _ = self.tx.send(Inbox::Command(command, Instant::now()));
    }
}

impl Drop for EmbeddedLink {
    fn drop(&mut self) {
        let _ = self.tx.send(Inbox::Stop);
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

struct SimThread {
    config: EmbeddedConfig,
    sim: Simulator,
    renderer: Renderer,
    sink: LinkSink,
    pilot_tx: Sender<Inbox>,
    pilot: Option<Pilot>,
    by: DrivenBy,
    expert: Controls,
    hold: super::speed_hold::SpeedHold,
    model: Option<Controls>,
    input_latency_s: Option<f64>,
    paused: bool,
    all_cameras: bool,
    pending_laps: Vec<crate::sim::race::LapRecord>,
    /// Edge excursions and collisions since the last frame.
    pending_incidents: Vec<crate::sim::race::Incident>,
    /// The stretch being practised.
    practice: Option<Practice>,
    /// Practice tries that ended since the last frame.
    pending_tries: Vec<TryEnd>,
}

impl SimThread {
    fn new(config: EmbeddedConfig, sink: LinkSink, pilot_tx: Sender<Inbox>) -> Self {
        let sim = Simulator::new(config.track.clone(), config.sim);
        Self {
            config,
            sim,
            renderer: Renderer::new(),
            sink,
            pilot_tx,
            pilot: None,
            by: DrivenBy::Expert,
            expert: Controls::default(),
            hold: super::speed_hold::SpeedHold::default(),
            model: None,
            input_latency_s: None,
            paused: false,
            all_cameras: false,
            pending_laps: Vec::new(),
            pending_incidents: Vec::new(),
            practice: None,
            pending_tries: Vec::new(),
        }
    }

    fn run(mut self, rx: &Receiver<Inbox>) {
        let dt = Duration::from_secs_f64(self.sim.dt());
        let mut next_step = Instant::now();
        loop {
            // Wait for the next step, handling whatever arrives meanwhile.
            loop {
                let wait = if self.paused {
                    Duration::from_millis(200)
                } else {
                    next_step.saturating_duration_since(Instant::now())
                };
                match rx.recv_timeout(wait) {
                    Ok(Inbox::Stop) | Err(RecvTimeoutError::Disconnected) => return,
                    Ok(Inbox::Command(c, at)) => self.command(c, at),
                    Ok(Inbox::Pilot(e)) => self.pilot_event(e),
                    Err(RecvTimeoutError::Timeout) if self.paused => next_step = Instant::now(),
                    Err(RecvTimeoutError::Timeout) => break,
                }
            }
            self.step();
            next_step += dt;
            // After a stall (a long model load, a suspended process) resume rather than race.
            if Instant::now().saturating_duration_since(next_step) > Duration::from_millis(250) {
                next_step = Instant::now();
            }
        }
    }

    fn step(&mut self) {
        let executed = match self.by {
            DrivenBy::Expert => {
                let car = self.sim.car();
                let dt = self.sim.dt();
                self.hold.apply(&car.params, self.expert, car.state.speed, dt)
            }
            // Until the first decision arrives the car coasts with the brakes on.
            DrivenBy::Pilot => self.model.unwrap_or(Controls { brake: 1.0, ..Controls::default() }),
        };
        if self.sim.frame_due() {
            let request =
                if self.all_cameras { CameraRequest::ALL_JPEG } else { CameraRequest::CENTER_JPEG };
            let frame = self.sim.frame(&mut self.renderer, request);
            self.deliver(frame, executed);
        }
        let events = self.sim.step(executed);
        self.pending_incidents.extend(self.sim.incidents(&events));
        match &mut self.practice {
            // Crossing the line on a stretch driven again and again is not a lap.
            None => self.pending_laps.extend(events.lap),
            Some(practice) => {
                if let Some(end) = practice.follow(&self.sim, &events) {
                    self.pending_tries.push(end);
                    practice.again(&mut self.sim);
                }
            }
        }
    }

    fn deliver(&mut self, frame: Frame, executed: Controls) {
        if let (Some(pilot), Some(jpeg)) =
            (&self.pilot, frame.cameras.center.as_ref().and_then(|c| c.jpeg.clone()))
        {
            pilot.submit(PilotFrame {
                seq: frame.seq,
                t: frame.t,
                jpeg,
                speed_mph: frame.speed_mph,
            });
        }
        let current_lap = Some(*self.sim.race().current_lap());
        (self.sink)(LinkEvent::Frame(Box::new(LinkFrame {
            frame,
            executed,
            by: self.by,
            laps: std::mem::take(&mut self.pending_laps),
            incidents: std::mem::take(&mut self.pending_incidents),
            practice_tries: std::mem::take(&mut self.pending_tries),
            current_lap,
            input_latency_s: self.input_latency_s.take(),
        })));
    }

    fn command(&mut self, command: LinkCommand, at: Instant) {
        match command {
            LinkCommand::Expert { controls, input_t } => {
                self.expert = controls.clamped();
                if let Some(t) = input_t {
                    let now = at.saturating_duration_since(self.config.origin).as_secs_f64();
                    self.input_latency_s = Some((now - t).max(0.0));
                }
            }
            LinkCommand::DriveBy(by) => {
                self.by = by;
                self.model = None;
            }
            LinkCommand::LoadModel(path) => self.load_model(&path),
            LinkCommand::SetSpeed(mph) => {
                self.config.set_speed_mph = mph;
                if let Some(p) = &self.pilot {
                    p.set_speed(mph);
                }
            }
            LinkCommand::SpeedCap(mph) => self.sim.set_speed_cap_mph(mph),
            LinkCommand::HoldSpeed(mph) => self.hold.set(mph),
            LinkCommand::Pause(paused) => self.paused = paused,
            LinkCommand::ResetCar => {
                let s = self.sim.track_point().s;
                self.sim.place(s, 0.0, 0.0);
            }
            LinkCommand::AllCameras(all) => self.all_cameras = all,
            LinkCommand::Practice(stretch) => {
                self.practice = stretch.map(|s| Practice::begin(&mut self.sim, s));
            }
        }
    }

    fn load_model(&mut self, path: &Path) {
        if let Some(pilot) = &self.pilot {
            pilot.reload(path.to_owned());
            return;
        }
        match load_policy(path, self.config.set_speed_mph) {
            Ok(policy) => {
                let heads = policy.model().meta.heads.trained();
                let tx = self.pilot_tx.clone();
                match Pilot::spawn(policy, Box::new(move |e| drop(tx.send(Inbox::Pilot(e))))) {
                    Ok(pilot) => {
                        self.pilot = Some(pilot);
                        (self.sink)(LinkEvent::ModelLoaded { path: path.to_owned(), heads });
                    }
                    Err(e) => (self.sink)(LinkEvent::Error(format!("cannot start the pilot: {e}"))),
                }
            }
            Err(e) => (self.sink)(LinkEvent::Error(e.to_string())),
        }
    }

    fn pilot_event(&mut self, event: PilotEvent) {
        match event {
            PilotEvent::Decision { seq, decision, latency_s } => {
                if self.by == DrivenBy::Pilot {
                    self.model = Some(decision.controls);
                }
                (self.sink)(LinkEvent::Decision { seq, decision, latency_s });
            }
            PilotEvent::Loaded { path, heads } => {
                (self.sink)(LinkEvent::ModelLoaded { path, heads });
            }
            PilotEvent::Failed(message) => (self.sink)(LinkEvent::Error(message)),
        }
    }
}
