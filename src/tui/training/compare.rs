//! After training: the new model runs the same protocol as the previous model's last evaluation
//! (same track, laps, set speed and cap), headless on an "eval" thread, so the two results sit
//! side by side on the train screen. Without an earlier evaluation it runs the method's
//! default: 5 laps on the drive screen's track at its set speed.

use std::path::PathBuf;
use std::sync::Arc;

use crate::eval::{EvalConfig, EvalReport, evaluate};
use crate::model::{HeadKind, Model};
use crate::sim::track::Track;
use crate::tui::event::{Event, EventSender};

/// What to evaluate, and how.
#[derive(Debug, Clone, PartialEq)]
pub struct CompareRequest {
    /// The new model.
    pub model: PathBuf,
    /// The track's name or file.
    pub track: String,
    /// Laps.
    pub laps: u32,
    /// Set speed, mph; `None` drives a two-head model on its own throttle.
    pub set_speed_mph: Option<f64>,
    /// Speed cap, mph.
    pub speed_cap_mph: f64,
}

impl CompareRequest {
    /// The protocol of `previous`, or 5 laps on `track` at `set_speed_mph` under `speed_cap_mph`.
    pub fn like(
        model: PathBuf,
        previous: Option<&EvalReport>,
        track: &str,
        set_speed_mph: f64,
        speed_cap_mph: f64,
    ) -> Self {
        match previous {
            Some(p) => Self {
                model,
                track: p.track.clone(),
                laps: p.laps_requested,
                set_speed_mph: p.set_speed_mph,
                speed_cap_mph: p.speed_cap_mph,
            },
            None => Self {
                model,
                track: track.to_owned(),
                laps: crate::tui::live_eval::LAPS,
                set_speed_mph: Some(set_speed_mph),
                speed_cap_mph,
            },
        }
    }
}

fn run(request: &CompareRequest) -> anyhow::Result<EvalReport> {
    let track: Arc<Track> = Track::resolve(&request.track)?;
    let set_speed_mph = match request.set_speed_mph {
        // The previous model drove on its own throttle; a steering-only successor cannot, so it
        // gets the cruise control at the cap.
        None if !Model::load(&request.model)?.meta.trained(HeadKind::Throttle) => {
            Some(request.speed_cap_mph)
        }
        s => s,
    };
    let config = EvalConfig {
        track,
        laps: request.laps,
        set_speed_mph,
        speed_cap_mph: request.speed_cap_mph,
    };
    evaluate(&request.model, &config)
}

/// Starts the evaluation on the "eval" thread; the result comes back as
/// [`Event::Compared`].
pub fn spawn(request: CompareRequest, events: EventSender) -> std::io::Result<()> {
    std::thread::Builder::new().name("eval".into()).spawn(move || {
        let result = run(&request).map(Box::new).map_err(|e| crate::errors::one_line(&e));
        events.send(Event::Training(super::TrainUpdate::Compared(result)));
    })?;
    Ok(())
}
