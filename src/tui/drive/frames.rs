//! The drive state's reactions to what arrives whichever screen shows: simulator frames and
//! model decisions from the link, the recorder's reports, gamepads coming and going, and the
//! intervention tags a takeover writes into the recording.

use crate::dagger::{PRE_INTERVENTION_S, before_intervention_tag, intervention_tag};
use crate::input::gamepad::PadEvent;
use crate::link::{LinkCommand, LinkEvent, LinkFrame};
use crate::recording::edits::{Edit, FrameRange};
use crate::recording::{RecordedFrame, RecorderEvent};
use crate::sim::Controls;
use crate::sim::race::IncidentKind;
use crate::tui::app::{App, DISCARD_S, ModelState, Recording};
use crate::tui::command::Command;
use crate::tui::control::Mode;
use crate::tui::widgets::camera::CameraView;
use std::sync::Arc;

impl App {
    pub(crate) fn link_event(&mut self, t: f64, event: LinkEvent, out: &mut Vec<Command>) {
        match event {
            LinkEvent::Ready(info) => {
                self.link_status = format!("{} ({})", info.name, info.cameras);
                self.say(format!("simulator: {}", info.name));
                if let Some(map) = &info.map {
                    out.push(Command::LoadPastIncidents(map.name.clone()));
                }
                self.link = Some(info);
                out.push(Command::Link(LinkCommand::SpeedCap(self.speed_cap_mph)));
                out.push(Command::Link(LinkCommand::SetSpeed(self.set_speed_mph)));
            }
            LinkEvent::Connected(who) => {
                self.connected = true;
                self.say(format!("connected: {who}"));
            }
            LinkEvent::Disconnected(why) => {
                self.connected = false;
                self.camera = None;
                self.say(format!("disconnected: {why}"));
                if self.control.mode != Mode::Manual {
                    let commands = self.control.disengage(None);
                    self.send_control(commands, out);
                }
            }
            LinkEvent::Frame(frame) => self.frame(t, *frame, out),
            LinkEvent::Decision { decision, latency_s, .. } => {
                self.timing.model_latency_s = Some(latency_s);
                if let Some(m) = &mut self.model {
                    m.decision = Some(decision);
                }
            }
            LinkEvent::ModelLoaded { path, heads } => {
                let name = path.file_name().map_or_else(
                    || path.display().to_string(),
                    |n| n.to_string_lossy().into_owned(),
                );
                self.say(format!("model loaded: {name} ({heads})"));
                self.model = Some(ModelState {
                    name,
                    path: Arc::from(path.display().to_string()),
                    heads,
                    decision: None,
                });
            }
            LinkEvent::Error(message) => self.say(message),
        }
    }

    fn frame(&mut self, t: f64, frame: LinkFrame, out: &mut Vec<Command>) {
        self.connected = true;
        self.frame_t = frame.frame.t;
        self.timing.frames.push_back(t);
        while self.timing.frames.front().is_some_and(|&f| t - f > 2.0) {
            self.timing.frames.pop_front();
        }
        self.timing.frames_received += 1;
        let first_id = self.failures_seen + 1;
        self.number_incidents(&frame.incidents);
        if let Some(latency) = frame.input_latency_s {
            self.timing.input_latency_s = Some(latency);
        }
        if let Some(c) = &frame.frame.cameras.center {
            self.camera = Some(CameraView {
                seq: frame.frame.seq,
                width: c.width,
                height: c.height,
                rgb: c.rgb.clone(),
            });
        }
        for lap in &frame.laps {
            self.say(format!(
                "lap {} in {:.2} s{}",
                self.laps.completed.len() + 1,
                lap.time_s,
                if lap.is_clean() { "" } else { " (not clean)" }
            ));
        }
        self.log_incidents(&frame, first_id);
        self.laps.update(&frame);
        self.practice_frame(t, &frame.practice_tries, out);
        if let Recording::On { submitted, start_t, .. } = &mut self.recording {
            let start = *start_t.get_or_insert(frame.frame.t);
            let mut record = RecordedFrame::from_sim(
                &frame.frame,
                self.control.mode.control_mode(),
                frame.executed,
            );
            record.t = frame.frame.t - start;
            // While the expert drives, the command the sim executed is the expert's; the
            // app's own value may already be a tick newer.
            record.expert = (frame.by == crate::link::DrivenBy::Expert).then_some(frame.executed);
            record.model = self.model.as_ref().and_then(|m| m.decision).map(|d| Controls {
                steering: d.prediction.steering,
                throttle: d.prediction.throttle.unwrap_or(d.controls.throttle),
                brake: d.controls.brake,
            });
            record.model_file =
                self.model.as_ref().filter(|m| m.decision.is_some()).map(|m| m.path.clone());
            record.intervention =
                (self.control.mode == Mode::Intervening).then_some(self.control.interventions);
            *submitted += 1;
            self.recorded_times.push_back(record.t);
            while self.recorded_times.front().is_some_and(|&f| record.t - f > DISCARD_S + 1.0) {
                self.recorded_times.pop_front();
            }
            out.push(Command::Record(Box::new(record)));
        }
        // After recording: a failing frame is then in the session, for review to jump to.
        self.evaluation_frame(t, &frame, out);
        self.last_frame = Some(frame);
    }

    /// Logs collisions, and edge excursions as they begin, with the lap they happened in and
    /// the number practice knows them by (the frame's first incident is `first_id`).
    fn log_incidents(&mut self, frame: &LinkFrame, first_id: u32) {
        let Some(truth) = frame.frame.truth else { return };
        let was_off =
            self.last_frame.as_ref().and_then(|f| f.frame.truth).is_some_and(|t| t.off_edge);
        let lap = truth.lap + 1;
        let speed = frame.frame.speed_mph;
        let id = |kind| {
            frame
                .incidents
                .iter()
                .position(|i| i.kind == kind)
                .map(|k| format!(" (#{})", first_id + k as u32))
                .unwrap_or_default()
        };
        if truth.collision {
            let id = id(IncidentKind::Collision);
            self.say(format!("collision in lap {lap} at {speed:.0} mph{id}"));
        } else if truth.off_edge && !was_off {
            let side = if truth.lateral_offset_m > 0.0 { "left" } else { "right" };
            let id = id(IncidentKind::EdgeExcursion);
            self.say(format!("edge excursion ({side}) in lap {lap} at {speed:.0} mph{id}"));
        }
    }

    pub(crate) fn recorder_event(&mut self, event: RecorderEvent) {
        match event {
            RecorderEvent::Progress(status) => {
                if let Recording::On { written, bytes, .. } = &mut self.recording {
                    *written = status.frames;
                    *bytes = status.bytes;
                }
            }
            RecorderEvent::Failed(message) => {
                self.recording = Recording::Off;
                self.say(message);
            }
            RecorderEvent::Finished(status) => {
                self.say(format!(
                    "recording closed: {} frames, {:.1} MB",
                    status.frames,
                    status.bytes as f64 / 1e6
                ));
            }
        }
    }

    /// While recording, tags the frames of each intervention (`intervention-N`) and the
    /// [`PRE_INTERVENTION_S`] before it (`before-intervention-N`: the states that led to the
    /// mistake), so review and training can find them.
    pub(crate) fn mark_intervention(&mut self, before: Mode, out: &mut Vec<Command>) {
        let now = self.control.mode;
        let Recording::On { submitted, .. } = self.recording else {
            self.intervention_from = None;
            return;
        };
        let n = submitted as usize;
        if before != Mode::Intervening && now == Mode::Intervening {
            let id = self.control.interventions;
            let last = self.recorded_times.back().copied().unwrap_or(0.0);
            let k = self
                .recorded_times
                .iter()
                .filter(|&&t| t > last - PRE_INTERVENTION_S + 1e-6)
                .count();
            if k > 0 {
                let range = FrameRange::new(n - k, n);
                out.push(Command::Edit(Edit::Tag { range, tag: before_intervention_tag(id) }));
            }
            self.intervention_from = Some((id, n));
        } else if before == Mode::Intervening
            && now != Mode::Intervening
            && let Some((id, from)) = self.intervention_from.take()
            && n > from
        {
            let range = FrameRange::new(from, n);
            out.push(Command::Edit(Edit::Tag { range, tag: intervention_tag(id) }));
        }
    }

    pub(crate) fn pad(&mut self, t: f64, event: PadEvent, out: &mut Vec<Command>) {
        match event {
            PadEvent::Connected { id, name } => {
                self.say(format!("gamepad connected: {name}"));
                self.pads.retain(|(i, _)| *i != id);
                self.pads.push((id, name));
            }
            PadEvent::Disconnected { id } => {
                self.pads.retain(|(i, _)| *i != id);
                // A pad pulled out mid-corner must not leave its last stick value applied.
                self.control.pad_raw.clear();
                self.say("gamepad disconnected");
                self.refresh(t, false, out);
            }
            PadEvent::Axis { axis, value, .. } => {
                self.control.pad_raw.insert(axis, value);
                self.control.pending_input_t = Some(t);
                self.refresh(t, false, out);
            }
            PadEvent::Button { button, pressed, .. } => {
                if let (true, Some(&action)) = (pressed, self.keymap.buttons.get(&button)) {
                    self.action(t, action, out);
                }
            }
            PadEvent::Unavailable(why) => {
                self.say(why.clone());
                self.pad_error = Some(why);
            }
        }
    }
}
