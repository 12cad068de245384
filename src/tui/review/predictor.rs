//! The "predictor" thread: runs the model over every frame's center image, in order, and sends
//! the steering predictions back in chunks, so review can plot them and find where the model
//! disagrees with the labels most. It stops when review quits.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::model::pilot::load_policy;
use crate::recording::reader::Session;
use crate::tui::event::{Event, EventSender, Notice, ReviewEvent};

const CHUNK: usize = 25;

/// The running thread and its stop flag.
#[derive(Debug)]
pub struct Predictor {
    stop: Arc<AtomicBool>,
    handle: std::thread::JoinHandle<()>,
}

impl Predictor {
    /// Starts the thread; a model that fails to load is reported in the log.
    pub fn spawn(
        model: PathBuf,
        session: Arc<Session>,
        events: EventSender,
    ) -> std::io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let handle = std::thread::Builder::new()
            .name("predictor".into())
            .spawn(move || predict(&model, &session, &events, &flag))?;
        Ok(Self { stop, handle })
    }

    /// Stops after the frame in progress and waits for the thread.
    pub fn stop(self) {
        self.stop.store(true, Ordering::Relaxed);
        let _ = self.handle.join();
    }
}

fn predict(model: &std::path::Path, session: &Session, events: &EventSender, stop: &AtomicBool) {
    let mut policy = match load_policy(model, 20.0) {
        Ok(p) => p,
        Err(e) => {
            events.send(Event::Notice(Notice::error(format!("model not loaded: {e}"))));
            return;
        }
    };
    let mut chunk = Vec::with_capacity(CHUNK);
    let mut start = 0;
    for (i, frame) in session.frames.iter().enumerate() {
        if stop.load(Ordering::Relaxed) {
            return;
        }
        let steering = frame.images[0]
            .as_ref()
            .filter(|img| img.present)
            .and_then(|img| std::fs::read(&img.path).ok())
            .and_then(|jpeg| policy.decide_jpeg(i as u64, frame.t, &jpeg, frame.speed_mph).ok())
            .map_or(f64::NAN, |d| d.prediction.steering);
        chunk.push(steering);
        if chunk.len() == CHUNK || i + 1 == session.frames.len() {
            let steering = std::mem::take(&mut chunk);
            if !events.send(Event::Review(ReviewEvent::Predictions { start, steering })) {
                return;
            }
            start = i + 1;
        }
    }
}
