//! The review screen's actions: navigation, playback, selection, and the edits it turns into
//! journal commands (delete, restore, tag, set, scale, offset, smooth, interpolate, shift,
//! overdub, undo, redo).

use super::app::{Overdub, Overlay, PromptKind, ReviewApp, ReviewCommand};
use super::marks;
use crate::input::Action;
use crate::recording::edits::{Edit, Labels, Smoothing};
use crate::tui::event_log::SCROLL_STEP;

impl ReviewApp {
    pub(super) fn action(&mut self, t: f64, action: Action, out: &mut Vec<ReviewCommand>) {
        if self.scroll_help(action) {
            return;
        }
        if is_navigation(action) {
            self.navigate(action, out);
            return;
        }
        match action {
            Action::PlayPause | Action::PlayFaster | Action::PlaySlower | Action::PlayReverse => {
                self.playback_action(t, action);
            }
            Action::NextEvent | Action::PrevEvent => {
                let found = if action == Action::NextEvent {
                    marks::next(&self.session, &self.view, self.event_kind, self.cursor)
                } else {
                    marks::previous(&self.session, &self.view, self.event_kind, self.cursor)
                };
                match found {
                    Some(i) => self.seek(i, out),
                    None => self.say(format!("no further {}", self.event_kind.name())),
                }
            }
            Action::EventKind => {
                self.event_kind = self.event_kind.next();
                self.say(format!("jumps go to: {}", self.event_kind.name()));
            }
            Action::GoTo => self.prompt = Some((PromptKind::GoTo, String::new())),
            Action::MarkIn => self.mark_in = Some(self.cursor),
            Action::MarkOut => {
                self.mark_out = Some(self.cursor);
                self.mark_in.get_or_insert(self.cursor);
            }
            Action::ClearSelection => {
                if self.overdub.take().is_some() {
                    self.playback = None;
                    self.say("overdub cancelled; nothing changed");
                } else {
                    self.mark_in = None;
                    self.mark_out = None;
                }
            }
            Action::DeleteSelection | Action::RestoreSelection | Action::InterpolateLabels => {
                let Some(range) = self.selection_or_say() else { return };
                out.push(ReviewCommand::Edit(match action {
                    Action::DeleteSelection => Edit::Delete { range },
                    Action::RestoreSelection => Edit::Restore { range },
                    _ => Edit::Interpolate { range, labels: self.labels },
                }));
            }
            Action::TagSelection
            | Action::SetLabels
            | Action::ScaleLabels
            | Action::OffsetLabels
            | Action::SmoothLabels
            | Action::ShiftLabels
                if self.selection_or_say().is_some() =>
            {
                let kind = match action {
                    Action::TagSelection => PromptKind::Tag,
                    Action::SetLabels => PromptKind::Set,
                    Action::ScaleLabels => PromptKind::Scale,
                    Action::OffsetLabels => PromptKind::Offset,
                    Action::SmoothLabels => PromptKind::Smooth,
                    _ => PromptKind::Shift,
                };
                self.prompt = Some((kind, String::new()));
            }
            Action::CycleLabels => {
                self.labels = match self.labels {
                    Labels::Steering => Labels::Throttle,
                    Labels::Throttle => Labels::Both,
                    Labels::Both => Labels::Steering,
                };
                self.say(format!("relabels change: {}", self.labels));
            }
            Action::Overdub => self.start_overdub(t, out),
            Action::Undo => out.push(ReviewCommand::Undo),
            Action::Redo => out.push(ReviewCommand::Redo),
            Action::LargestDisagreement => self.largest_disagreement(out),
            Action::Diagnostics => self.overlay = self.overlay.toggled(Overlay::Diagnostics),
            Action::TrackMap if self.track_map.is_some() => {
                self.overlay = self.overlay.toggled(Overlay::Map);
            }
            Action::TrackMap => {
                self.say("no track map: the session's track is not a built-in one, or its frames were not placed on it");
            }
            Action::Help => self.overlay = self.overlay.toggled(Overlay::Help),
            Action::Quit => self.quitting = true,
            _ => {}
        }
    }

    /// Moves the cursor by a navigation action (and stops playback).
    fn navigate(&mut self, action: Action, out: &mut Vec<ReviewCommand>) {
        self.playback = None;
        let seconds = match action {
            Action::Back1s => -1.0,
            Action::Forward1s => 1.0,
            Action::Back10s => -10.0,
            Action::Forward10s => 10.0,
            _ => 0.0,
        };
        let target = match action {
            Action::StepBack => self.cursor.saturating_sub(1),
            Action::StepForward => self.cursor + 1,
            Action::FirstFrame => 0,
            Action::LastFrame => self.len().saturating_sub(1),
            _ => self.frame_at(self.time_of(self.cursor) + seconds + 1e-6),
        };
        self.seek(target, out);
    }

    /// While the help is shown, page up and down scroll it; whether `action` did.
    fn scroll_help(&mut self, action: Action) -> bool {
        if self.overlay != Overlay::Help || !matches!(action, Action::Forward10s | Action::Back10s)
        {
            return false;
        }
        self.help_scroll = if action == Action::Forward10s {
            self.help_scroll.saturating_sub(SCROLL_STEP)
        } else {
            (self.help_scroll + SCROLL_STEP).min(Action::ALL.len())
        };
        true
    }

    fn playback_action(&mut self, t: f64, action: Action) {
        match action {
            Action::PlayPause => match self.playback {
                Some(_) => self.playback = None,
                None => self.play(self.rate, t),
            },
            Action::PlayFaster | Action::PlaySlower => {
                let magnitude = self.rate.abs();
                let magnitude = if action == Action::PlayFaster {
                    (magnitude * 2.0).min(4.0)
                } else {
                    (magnitude / 2.0).max(1.0)
                };
                let rate = magnitude.copysign(self.rate);
                if self.playback.is_some() {
                    self.play(rate, t);
                } else {
                    self.rate = rate;
                }
                self.say(format!("playback {}", rate_name(rate)));
            }
            Action::PlayReverse => {
                let rate = -self.rate;
                if self.playback.is_some() {
                    self.play(rate, t);
                } else {
                    self.rate = rate;
                }
                self.say(format!("playback {}", rate_name(rate)));
            }
            _ => {}
        }
    }

    fn selection_or_say(&mut self) -> Option<crate::recording::edits::FrameRange> {
        let s = self.selection();
        if s.is_none() {
            self.say("select frames first: mark in (i) and out (o)");
        }
        s
    }

    pub(super) fn submit(&mut self, kind: PromptKind, text: &str, out: &mut Vec<ReviewCommand>) {
        let text = text.trim();
        if kind == PromptKind::GoTo {
            match parse_position(text) {
                Some(Position::Frame(i)) => self.seek(i, out),
                Some(Position::Time(s)) => {
                    let i = self.frame_at(self.time_of(0) + s);
                    self.seek(i, out);
                }
                None => self.say(format!("`{text}` is not a frame number or a time like 95.5s")),
            }
            return;
        }
        let Some(range) = self.selection() else { return };
        let labels = self.labels;
        let number = text.parse::<f64>().ok().filter(|v| v.is_finite());
        let edit = match (kind, number) {
            (PromptKind::Tag, _) if !text.is_empty() => {
                Some(Edit::Tag { range, tag: text.to_owned() })
            }
            (PromptKind::Set, Some(value)) => Some(Edit::Set { range, labels, value }),
            (PromptKind::Scale, Some(factor)) => Some(Edit::Scale { range, labels, factor }),
            (PromptKind::Offset, Some(delta)) => Some(Edit::Offset { range, labels, delta }),
            (PromptKind::Shift, Some(n)) if n.fract() == 0.0 => {
                Some(Edit::Shift { range, labels, frames: n as i64 })
            }
            (PromptKind::Smooth, _) => {
                parse_smoothing(text).map(|smoothing| Edit::Smooth { range, labels, smoothing })
            }
            _ => None,
        };
        match edit {
            Some(e) => out.push(ReviewCommand::Edit(e)),
            None => self.say(format!("`{text}` is not a valid value here")),
        }
    }

    fn start_overdub(&mut self, t: f64, out: &mut Vec<ReviewCommand>) {
        let Some(range) = self.selection_or_say() else { return };
        self.seek(range.start, out);
        self.control.keyboard.release_all(t);
        self.overdub = Some(Overdub { range, steering: Vec::new(), throttle: Vec::new() });
        self.play(1.0, t);
        self.say(format!(
            "overdub {}..{}: drive with the driving keys or the pad; esc cancels",
            range.start, range.end
        ));
    }

    /// Records the expert's command for every frame the playhead has passed, up to `target`.
    pub(super) fn overdub_frames(&mut self, t: f64, target: usize) {
        self.control.refresh(&self.keymap, t, false, crate::sim::Controls::default(), 0.0);
        let e = self.control.expert;
        let Some(o) = self.overdub.as_mut() else { return };
        while o.range.start + o.steering.len() <= target && o.steering.len() < o.range.len() {
            o.steering.push(e.steering);
            o.throttle.push(e.throttle);
        }
    }

    pub(super) fn finish_overdub(&mut self, out: &mut Vec<ReviewCommand>) {
        let Some(mut o) = self.overdub.take() else { return };
        let n = o.range.len();
        let last =
            (o.steering.last().copied().unwrap_or(0.0), o.throttle.last().copied().unwrap_or(0.0));
        o.steering.resize(n, last.0);
        o.throttle.resize(n, last.1);
        let steering = self.labels.steering().then_some(o.steering);
        let throttle = self.labels.throttle().then_some(o.throttle);
        out.push(ReviewCommand::Edit(Edit::Overdub { range: o.range, steering, throttle }));
    }

    fn largest_disagreement(&mut self, out: &mut Vec<ReviewCommand>) {
        let best = self
            .predictions
            .iter()
            .zip(&self.view.frames)
            .enumerate()
            .filter_map(|(i, (p, f))| p.map(|p| (i, (p - f.steering).abs())))
            .filter(|&(i, _)| !self.view.frames[i].deleted)
            .max_by(|a, b| a.1.total_cmp(&b.1));
        match best {
            Some((i, d)) => {
                self.seek(i, out);
                self.say(format!("largest disagreement: frame {i}, {d:.2}"));
            }
            None => self.say("no model predictions (pitwall review --model FILE)"),
        }
    }
}

enum Position {
    Frame(usize),
    Time(f64),
}

fn parse_position(text: &str) -> Option<Position> {
    if let Some(s) = text.strip_suffix('s') {
        return s
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v >= 0.0)
            .map(Position::Time);
    }
    if let Ok(i) = text.parse::<usize>() {
        return Some(Position::Frame(i));
    }
    // m:ss
    let (m, s) = text.split_once(':')?;
    let t = m.parse::<f64>().ok()? * 60.0 + s.parse::<f64>().ok()?;
    t.is_finite().then_some(Position::Time(t))
}

fn parse_smoothing(text: &str) -> Option<Smoothing> {
    if let Some(sigma) = text.strip_prefix('g') {
        return sigma.parse().ok().map(|sigma| Smoothing::Gaussian { sigma });
    }
    text.parse().ok().map(|window| Smoothing::MovingAverage { window })
}

/// "1x", "4x", "-2x".
pub fn rate_name(rate: f64) -> String {
    format!("{rate:.0}x")
}

/// Whether an action moves the cursor (and stops playback).
fn is_navigation(action: Action) -> bool {
    matches!(
        action,
        Action::StepBack
            | Action::StepForward
            | Action::Back1s
            | Action::Forward1s
            | Action::Back10s
            | Action::Forward10s
            | Action::FirstFrame
            | Action::LastFrame
    )
}
