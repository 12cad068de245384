//! Headless runs of the scripted expert: N laps on a track, as fast as the machine allows or
//! paced to real time, with the requested cameras rendered every frame.

use std::cell::Cell;
use std::ops::ControlFlow;
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::camera::Renderer;
use super::car::MPS_PER_MPH;
use super::controls::{Controls, Frame};
use super::encoder::FrameEncoder;
use super::expert::{Expert, ExpertConfig};
use super::race::{Incident, LapRecord};
use super::simulator::{CameraRequest, SimConfig, Simulator};
use super::track::Track;

/// How to pace a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    /// As fast as possible.
    Headless,
    /// Simulation time follows the wall clock.
    RealTime,
}

/// A headless expert run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The track.
    pub track: Arc<Track>,
    /// Simulator setup.
    pub sim: SimConfig,
    /// Expert setup.
    pub expert: ExpertConfig,
    /// Laps to drive.
    pub laps: u32,
    /// Cameras to render each frame.
    pub cameras: CameraRequest,
    /// Pacing.
    pub pacing: Pacing,
}

/// What a run did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunReport {
    /// Track name.
    pub track: String,
    /// Completed laps.
    pub laps: Vec<LapRecord>,
    /// Every edge excursion and collision, where it happened.
    pub incidents: Vec<Incident>,
    /// Top speed over the run.
    pub max_speed_mph: f64,
    /// Simulated time.
    pub sim_s: f64,
    /// Wall-clock time.
    pub wall_s: f64,
    /// Frames produced.
    pub frames: u64,
    /// False when the run stopped on its time limit before all laps were done.
    pub completed: bool,
}

impl RunReport {
    /// Simulated seconds per wall-clock second.
    pub fn realtime_factor(&self) -> f64 {
        self.sim_s / self.wall_s.max(1e-9)
    }
}

/// Whoever drives a headless run.
pub trait Driver {
    /// The command for the next physics step (100 Hz). `frame` is the frame taken at this step
    /// when one was (10 Hz) and the driver [`sees_frames`](Driver::sees_frames).
    fn control(&mut self, sim: &Simulator, frame: Option<&Frame>) -> Controls;

    /// Whether the driver looks at camera frames (a model) rather than the simulator's state
    /// (the scripted expert). Frames are then encoded inline, so the driver sees each at once.
    fn sees_frames(&self) -> bool {
        false
    }
}

impl Driver for Expert {
    fn control(&mut self, sim: &Simulator, _frame: Option<&Frame>) -> Controls {
        Expert::control(self, sim)
    }
}

/// Drives `options.laps` laps with the scripted expert (see [`run`]), on a pool thread
/// ([`crate::threads::on_pool`]): each frame's render is split over the cores.
pub fn run_expert(
    options: &RunOptions,
    on_frame: impl FnMut(&Frame, Controls) -> ControlFlow<()> + Send,
) -> RunReport {
    crate::threads::on_pool(|| {
        let mut expert = Expert::new(
            &options.track,
            options.expert,
            options.sim.car,
            options.sim.speed_cap_mph * MPS_PER_MPH,
        );
        run(options, &mut expert, on_frame)
    })
}

/// Drives `options.laps` laps with `driver`, handing every frame to `on_frame` in order with
/// the command the driver gave on seeing it. `on_frame` returning `ControlFlow::Break` ends
/// the run early (a recorder that failed); the report then says it did not complete.
///
/// When JPEGs are asked for and the driver does not look at frames, they are encoded on a
/// worker thread while the next frames render, so `on_frame` may see a frame up to
/// [`super::encoder::IN_FLIGHT`] frames after it was taken.
pub fn run(
    options: &RunOptions,
    driver: &mut dyn Driver,
    mut on_frame: impl FnMut(&Frame, Controls) -> ControlFlow<()>,
) -> RunReport {
    let mut sim = Simulator::new(options.track.clone(), options.sim);
    let mut renderer = Renderer::new();
    // A run that cannot average 3 m/s is stuck; stop it rather than spin forever.
    let time_limit = f64::from(options.laps) * options.track.length() / 3.0 + 60.0;
    let started = Instant::now();
    let mut frames = 0;
    let mut max_speed: f64 = 0.0;
    let mut incidents = Vec::new();
    let stopped = Cell::new(false);
    let mut deliver = |f: Frame, command: Controls| {
        if !stopped.get() && on_frame(&f, command).is_break() {
            stopped.set(true);
        }
    };
    // Without a worker thread (the OS refused one) frames are encoded inline instead.
    let mut encoder = if options.cameras.jpeg && !driver.sees_frames() {
        FrameEncoder::spawn().ok()
    } else {
        None
    };
    let render_request =
        CameraRequest { jpeg: options.cameras.jpeg && encoder.is_none(), ..options.cameras };
    while (sim.race().laps().len() as u32) < options.laps
        && sim.time() < time_limit
        && !stopped.get()
    {
        // The command is decided on the state the frame shows, so it is the frame's label.
        let frame = sim.frame_due().then(|| sim.frame(&mut renderer, render_request));
        let controls = driver.control(&sim, frame.as_ref().filter(|_| driver.sees_frames()));
        if let Some(frame) = frame {
            frames += 1;
            let t = frame.t;
            match &mut encoder {
                Some(encoder) => encoder.submit(frame, controls, &mut deliver),
                None => deliver(frame, controls),
            }
            if options.pacing == Pacing::RealTime {
                let ahead = t - started.elapsed().as_secs_f64();
                if ahead > 0.0 {
                    std::thread::sleep(Duration::from_secs_f64(ahead));
                }
            }
        }
        let events = sim.step(controls);
        incidents.extend(sim.incidents(&events));
        max_speed = max_speed.max(sim.car().state.speed / MPS_PER_MPH);
    }
    if let Some(encoder) = encoder {
        encoder.finish(&mut deliver);
    }
    RunReport {
        track: options.track.name.clone(),
        laps: sim.race().laps().to_vec(),
        incidents,
        max_speed_mph: max_speed,
        sim_s: sim.time(),
        wall_s: started.elapsed().as_secs_f64(),
        frames,
        completed: sim.race().laps().len() as u32 >= options.laps && !stopped.get(),
    }
}
