//! The expert in the loop, headless: a model drives the built-in simulator while the scripted
//! expert rides along, labels every frame the model visits (DAgger: the states the model's own
//! mistakes lead to, with the expert's answer to each), and takes over when the car strays too
//! far from the expert's line (HG-DAgger: the intervening human), handing back once the car is
//! on the line again.
//!
//! Who executes each frame's command: the expert while it has taken over; otherwise the expert
//! with probability `beta` and the model with `1 - beta` (DAgger's mixing; `beta = 0` lets the
//! model drive every frame it is not rescued). The choice is made per frame (10 Hz) and held
//! until the next; the expert's controller runs every physics step either way, so its state
//! follows the car.

use std::cell::RefCell;
use std::rc::Rc;

use crate::model::pilot::Policy;
use crate::recording::ControlMode;
use crate::recording::edits::{Edit, FrameRange};
use crate::sim::expert::Expert;
use crate::sim::rng::SplitMix64;
use crate::sim::run::Driver;
use crate::sim::{Controls, Frame, Simulator};

/// When the expert takes over from the model and hands back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Takeover {
    /// Distance from the expert's planned line, metres, that makes the expert take over.
    pub offset_m: f64,
    /// Distance from the line, metres, below which the expert hands back...
    pub hand_back_m: f64,
    /// ...once it has driven at least this long, seconds.
    pub min_s: f64,
}

impl Default for Takeover {
    fn default() -> Self {
        Self { offset_m: 1.0, hand_back_m: 0.3, min_s: 1.0 }
    }
}

/// How the expert rides along.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DaggerConfig {
    /// Probability that the expert's command is executed on a frame it has not taken over.
    pub beta: f64,
    /// The takeover rule; `None` never takes over (a collision then puts the car back on the
    /// track at rest, as in any run, and the model drives on).
    pub takeover: Option<Takeover>,
    /// Seed of the mixing draws.
    pub seed: u64,
}

impl Default for DaggerConfig {
    fn default() -> Self {
        Self { beta: 0.0, takeover: Some(Takeover::default()), seed: 1 }
    }
}

/// What happened on one frame, for the recorder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameNote {
    /// The frame.
    pub seq: u64,
    /// `Intervention` while the expert has taken over, `Dagger` otherwise.
    pub control: ControlMode,
    /// The expert's command on the frame: the label.
    pub expert: Controls,
    /// The model's command on the frame, when it could decide.
    pub model: Option<Controls>,
    /// The command executed until the next frame.
    pub executed: Controls,
    /// The intervention (1 for the run's first) while the expert has taken over.
    pub intervention: Option<u32>,
}

/// Where the driver leaves the note of the latest frame.
pub type NoteCell = Rc<RefCell<Option<FrameNote>>>;

/// The ride-along driver for [`crate::sim::run::run`].
#[derive(Debug)]
pub struct DaggerDriver {
    policy: Policy,
    expert: Expert,
    config: DaggerConfig,
    rng: SplitMix64,
    /// Whether the expert executes until the next frame.
    expert_executes: bool,
    model_command: Controls,
    /// The current intervention's id and start time.
    taken_over: Option<(u32, f64)>,
    interventions: u32,
    /// The note of the latest frame, read by the run's frame callback (frames a model sees
    /// are delivered inline, right after the driver saw them).
    note: NoteCell,
    /// Frames the model could not decide on, in order.
    pub errors: Vec<String>,
}

impl DaggerDriver {
    /// A driver; the returned cell holds the note of the latest frame.
    pub fn new(policy: Policy, expert: Expert, config: DaggerConfig) -> (Self, NoteCell) {
        let note = Rc::new(RefCell::new(None));
        let driver = Self {
            policy,
            expert,
            rng: SplitMix64::new(config.seed),
            config,
            expert_executes: false,
            model_command: Controls::default(),
            taken_over: None,
            interventions: 0,
            note: note.clone(),
            errors: Vec::new(),
        };
        (driver, note)
    }

    /// Interventions so far.
    pub fn interventions(&self) -> u32 {
        self.interventions
    }

    fn decide_model(&mut self, frame: &Frame) -> Option<Controls> {
        match self.policy.decide_frame(frame) {
            Ok(d) => Some(d.controls),
            Err(e) => {
                self.errors.push(e.to_string());
                None
            }
        }
    }

    /// Updates the takeover state from how far the car is from the expert's line.
    fn follow_takeover(&mut self, t: f64, distance_m: f64, off_edge: bool) {
        let Some(rule) = self.config.takeover else { return };
        match self.taken_over {
            None if distance_m > rule.offset_m || off_edge => {
                self.interventions += 1;
                self.taken_over = Some((self.interventions, t));
            }
            Some((_, since)) if t - since >= rule.min_s && distance_m < rule.hand_back_m => {
                self.taken_over = None;
            }
            _ => {}
        }
    }
}

impl Driver for DaggerDriver {
    fn control(&mut self, sim: &Simulator, frame: Option<&Frame>) -> Controls {
        // Every physics step, so the expert's cruise control and plan follow the car.
        let expert = self.expert.control(sim);
        if let Some(frame) = frame {
            let model = self.decide_model(frame);
            let distance = (sim.track_point().d - self.expert.target_offset()).abs();
            let off_edge = frame.truth.is_some_and(|t| t.off_edge);
            self.follow_takeover(frame.t, distance, off_edge);
            // A frame the model cannot decide on is the expert's to drive.
            self.expert_executes = self.taken_over.is_some()
                || model.is_none()
                || (self.config.beta > 0.0 && self.rng.next_f64() < self.config.beta);
            self.model_command = model.unwrap_or(expert);
            let executed = if self.expert_executes { expert } else { self.model_command };
            *self.note.borrow_mut() = Some(FrameNote {
                seq: frame.seq,
                control: if self.taken_over.is_some() {
                    ControlMode::Intervention
                } else {
                    ControlMode::Dagger
                },
                expert,
                model,
                executed,
                intervention: self.taken_over.map(|(id, _)| id),
            });
        }
        if self.expert_executes { expert } else { self.model_command }
    }

    fn sees_frames(&self) -> bool {
        true
    }
}

/// Seconds before a takeover that are tagged as having led to it.
pub const PRE_INTERVENTION_S: f64 = 3.0;

/// The tags a recording's interventions get, as review and the TUI's recorder write them:
/// `intervention-N` on the frames the expert drove, `before-intervention-N` on the
/// [`PRE_INTERVENTION_S`] before the takeover (the states that led to the mistake). `frames`
/// holds each recorded frame's time and intervention, from the session's frame `base` on.
pub fn intervention_tags(frames: &[(f64, Option<u32>)], base: usize) -> Vec<Edit> {
    let mut edits = Vec::new();
    let mut i = 0;
    while i < frames.len() {
        let Some(id) = frames[i].1 else {
            i += 1;
            continue;
        };
        let start = i;
        while i < frames.len() && frames[i].1 == Some(id) {
            i += 1;
        }
        let takeover_t = frames[start].0;
        let lead_in = frames[..start]
            .iter()
            .rev()
            .take_while(|(t, intervention)| {
                intervention.is_none() && *t > takeover_t - PRE_INTERVENTION_S - 1e-6
            })
            .count();
        if lead_in > 0 {
            edits.push(Edit::Tag {
                range: FrameRange::new(base + start - lead_in, base + start),
                tag: format!("before-intervention-{id}"),
            });
        }
        edits.push(Edit::Tag {
            range: FrameRange::new(base + start, base + i),
            tag: format!("intervention-{id}"),
        });
    }
    edits
}
