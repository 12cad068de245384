//! Practice headless: a driver (the DAgger ride-along, for `pitwall record --practice-failures`)
//! drives the stretches before an evaluation's failures instead of whole laps, each from the
//! state the evaluation recorded, so the expert's labels land where the model went wrong.

use std::ops::ControlFlow;
use std::time::Instant;

use super::camera::Renderer;
use super::controls::{Controls, Frame};
use super::practice::{Practice, Stretch, TryEnd};
use super::run::{Driver, RunOptions};
use super::simulator::Simulator;

/// Which stretches a practice run drives, and for how long.
#[derive(Debug, Clone)]
pub struct PracticePlan {
    /// The stretches, in the order they are driven.
    pub stretches: Vec<Stretch>,
    /// Frames to record: the stretches are driven round and round until there are this many.
    /// `None` drives each once.
    pub frames: Option<u64>,
}

/// What a practice run did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PracticeReport {
    /// Every try, in order.
    pub tries: Vec<TryEnd>,
    /// Frames produced.
    pub frames: u64,
    /// Simulated time.
    pub sim_s: f64,
    /// Wall-clock time.
    pub wall_s: f64,
}

/// Drives `plan` with `driver` on the track and car of `options` (its lap count is not used),
/// handing every frame to `on_frame` with the command the driver gave on seeing it and the
/// number of the failure being practised. `on_frame` returning `ControlFlow::Break` ends the
/// run. Frames are rendered and encoded inline: the ride-along driver looks at each.
pub fn run_practice(
    options: &RunOptions,
    plan: &PracticePlan,
    driver: &mut dyn Driver,
    mut on_frame: impl FnMut(&Frame, Controls, u32) -> ControlFlow<()>,
) -> PracticeReport {
    let started = Instant::now();
    let mut sim = Simulator::new(options.track.clone(), options.sim);
    let mut renderer = Renderer::new();
    let mut tries = Vec::new();
    let mut frames = 0;
    let enough = |frames: u64, round: usize| match plan.frames {
        Some(budget) => frames >= budget,
        None => round > 0,
    };
    'plan: for round in 0.. {
        for stretch in &plan.stretches {
            if enough(frames, round) {
                break 'plan;
            }
            let mut practice = Practice::begin(&mut sim, *stretch);
            loop {
                let frame = sim.frame_due().then(|| sim.frame(&mut renderer, options.cameras));
                let controls =
                    driver.control(&sim, frame.as_ref().filter(|_| driver.sees_frames()));
                if let Some(frame) = &frame {
                    frames += 1;
                    if on_frame(frame, controls, stretch.failure.id).is_break() {
                        break 'plan;
                    }
                }
                let events = sim.step(controls);
                if let Some(end) = practice.follow(&sim, &events) {
                    tries.push(end);
                    break;
                }
                if frame.is_some() && plan.frames.is_some() && enough(frames, round) {
                    break 'plan;
                }
            }
        }
        if plan.stretches.is_empty() {
            break;
        }
    }
    PracticeReport { tries, frames, sim_s: sim.time(), wall_s: started.elapsed().as_secs_f64() }
}
