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

/// Whether the expert has taken over, and how often it has.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TakeoverState {
    /// The current intervention's id (1 for the first) and the time it started.
    pub current: Option<(u32, f64)>,
    /// Takeovers so far.
    pub count: u32,
}

impl TakeoverState {
    /// Follows one frame at time `t`, `distance_m` from the expert's line; returns the
    /// intervention the frame belongs to.
    pub fn follow(
        &mut self,
        rule: &Takeover,
        t: f64,
        distance_m: f64,
        off_edge: bool,
    ) -> Option<u32> {
        match self.current {
            None if distance_m > rule.offset_m || off_edge => {
                self.count += 1;
                self.current = Some((self.count, t));
            }
            Some((_, since)) if t - since >= rule.min_s && distance_m < rule.hand_back_m => {
                self.current = None;
            }
            _ => {}
        }
        self.current.map(|(id, _)| id)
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
    takeover: TakeoverState,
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
            takeover: TakeoverState::default(),
            note: note.clone(),
            errors: Vec::new(),
        };
        (driver, note)
    }

    /// Interventions so far.
    pub fn interventions(&self) -> u32 {
        self.takeover.count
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
}

impl Driver for DaggerDriver {
    fn control(&mut self, sim: &Simulator, frame: Option<&Frame>) -> Controls {
        // Every physics step, so the expert's cruise control and plan follow the car.
        let expert = self.expert.control(sim);
        if let Some(frame) = frame {
            let model = self.decide_model(frame);
            let distance = (sim.track_point().d - self.expert.target_offset()).abs();
            let off_edge = frame.truth.is_some_and(|t| t.off_edge);
            let intervention = match &self.config.takeover {
                Some(rule) => self.takeover.follow(rule, frame.t, distance, off_edge),
                None => None,
            };
            // A frame the model cannot decide on is the expert's to drive.
            self.expert_executes = intervention.is_some()
                || model.is_none()
                || (self.config.beta > 0.0 && self.rng.next_f64() < self.config.beta);
            self.model_command = model.unwrap_or(expert);
            *self.note.borrow_mut() = Some(FrameNote {
                seq: frame.seq,
                control: if intervention.is_some() {
                    ControlMode::Intervention
                } else {
                    ControlMode::Dagger
                },
                expert,
                model,
                intervention,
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

/// The tag on the frames of intervention `id`.
pub fn intervention_tag(id: u32) -> String {
    format!("intervention-{id}")
}

/// The tag on the [`PRE_INTERVENTION_S`] before intervention `id`.
pub fn before_intervention_tag(id: u32) -> String {
    format!("before-intervention-{id}")
}

/// Whether `tag` is one the recorder writes for an intervention (training reads them, so
/// review's undo leaves them alone).
pub fn is_intervention_tag(tag: &str) -> bool {
    let number =
        tag.strip_prefix("before-intervention-").or_else(|| tag.strip_prefix("intervention-"));
    number.is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
}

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
                tag: before_intervention_tag(id),
            });
        }
        edits.push(Edit::Tag {
            range: FrameRange::new(base + start, base + i),
            tag: intervention_tag(id),
        });
    }
    edits
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_expert_takes_over_past_the_offset_and_hands_back_on_the_line_after_min_s() {
        let rule = Takeover::default();
        let mut state = TakeoverState::default();
        let mut follow = |t: f64, d: f64, edge: bool| state.follow(&rule, t, d, edge);
        assert_eq!(follow(0.0, 0.9, false), None, "within the offset: the model drives");
        assert_eq!(follow(0.1, 1.1, false), Some(1), "past it: takeover 1");
        assert_eq!(follow(0.5, 0.1, false), Some(1), "on the line, but not yet min_s");
        assert_eq!(follow(1.0, 0.5, false), Some(1), "min_s, but not yet on the line");
        assert_eq!(follow(1.2, 0.2, false), None, "handed back");
        assert_eq!(follow(1.3, 0.0, true), Some(2), "a wheel beyond the edge: takeover 2");
        assert_eq!(state.count, 2);
    }

    #[test]
    fn tags_cover_each_intervention_and_the_seconds_before_it_but_not_an_earlier_one() {
        // 10 Hz from frame 100 of the session on: intervention 1 at 40..50, 2 at 52..60.
        let frames: Vec<(f64, Option<u32>)> = (0..70)
            .map(|i| {
                let id = match i {
                    40..50 => Some(1),
                    52..60 => Some(2),
                    _ => None,
                };
                (f64::from(i) * 0.1, id)
            })
            .collect();
        let tags: Vec<(String, usize, usize)> = intervention_tags(&frames, 100)
            .into_iter()
            .map(|e| match e {
                Edit::Tag { range, tag } => (tag, range.start, range.end),
                other => panic!("{other:?}"),
            })
            .collect();
        let expected = [
            ("before-intervention-1", 110, 140),
            ("intervention-1", 140, 150),
            ("before-intervention-2", 150, 152),
            ("intervention-2", 152, 160),
        ];
        let expected: Vec<_> = expected.iter().map(|(t, s, e)| ((*t).to_owned(), *s, *e)).collect();
        assert_eq!(tags, expected);
    }
}
