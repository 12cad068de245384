//! JPEG encoding off the render path: a named worker thread that encodes the camera images of
//! frames handed to it and gives the frames back in order.
//!
//! Why: in a headless run the center camera costs about 1.6 ms to render (on both cores) and
//! 0.5 ms to encode (on one). Encoding frame N while frame N+1 renders fills the idle core
//! time, which is what takes headless data generation past 50x real time. Frames come back at
//! most [`IN_FLIGHT`] frames late, so this suits consumers that record or count frames, not a
//! control loop (which takes the raw pixels straight from the renderer).

use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, sync_channel};
use std::thread::JoinHandle;

use super::camera::encode_jpeg;
use super::controls::{CameraImage, Frame};

/// Frames queued for encoding before [`FrameEncoder::submit`] waits.
pub const IN_FLIGHT: usize = 2;

/// The encoder thread and its two channels. Each frame travels with a tag of type `T` (the
/// command issued at that frame, say) that comes back with it untouched.
#[derive(Debug)]
pub struct FrameEncoder<T = ()> {
    to_worker: Option<SyncSender<(Frame, T)>>,
    from_worker: Receiver<(Frame, T)>,
    worker: Option<JoinHandle<()>>,
}

impl<T: Send + 'static> FrameEncoder<T> {
    /// Starts the worker thread.
    pub fn spawn() -> std::io::Result<Self> {
        let (to_worker, inbox) = sync_channel::<(Frame, T)>(IN_FLIGHT);
        let (outbox, from_worker) = sync_channel::<(Frame, T)>(IN_FLIGHT);
        let worker = std::thread::Builder::new().name("jpeg-encoder".into()).spawn(move || {
            for (mut frame, tag) in inbox {
                let c = &mut frame.cameras;
                for image in [&mut c.center, &mut c.left, &mut c.right].into_iter().flatten() {
                    encode_in_place(image);
                }
                if outbox.send((frame, tag)).is_err() {
                    return;
                }
            }
        })?;
        Ok(Self { to_worker: Some(to_worker), from_worker, worker: Some(worker) })
    }

    /// Queues a frame; its cameras without JPEG bytes get them. Waits while the queue is full,
    /// handing finished frames to `done` meanwhile so the two threads cannot block each other.
    pub fn submit(&mut self, frame: Frame, tag: T, done: &mut impl FnMut(Frame, T)) {
        let mut pending = Some((frame, tag));
        while let Some(frame) = pending.take() {
            let Some(tx) = &self.to_worker else { return };
            match tx.try_send(frame) {
                Ok(()) => {}
                Err(std::sync::mpsc::TrySendError::Full(frame)) => {
                    // Wait for one finished frame, which frees a slot.
                    match self.from_worker.recv() {
                        Ok((f, t)) => done(f, t),
                        Err(_) => return,
                    }
                    pending = Some(frame);
                }
                Err(std::sync::mpsc::TrySendError::Disconnected(_)) => return,
            }
        }
        self.poll(done);
    }

    /// Hands every frame finished so far to `done`, without waiting.
    pub fn poll(&mut self, done: &mut impl FnMut(Frame, T)) {
        loop {
            match self.from_worker.try_recv() {
                Ok((f, t)) => done(f, t),
                Err(TryRecvError::Empty | TryRecvError::Disconnected) => return,
            }
        }
    }

    /// Waits for every queued frame, hands them to `done`, and stops the worker.
    ///
    /// # Panics
    /// If the worker panicked (an encoder bug: it only encodes in-memory buffers).
    pub fn finish(mut self, done: &mut impl FnMut(Frame, T)) {
        self.to_worker = None;
        for (f, t) in &self.from_worker {
            done(f, t);
        }
        if let Some(worker) = self.worker.take() {
            // The worker only encodes in-memory buffers; a panic there is a bug worth surfacing.
            worker.join().expect("the JPEG encoder thread panicked");
        }
    }
}

fn encode_in_place(image: &mut CameraImage) {
    if image.jpeg.is_none() {
        image.jpeg = Some(encode_jpeg(&image.rgb, image.width, image.height));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::camera::Renderer;
    use crate::sim::simulator::{CameraRequest, SimConfig, Simulator};
    use crate::sim::track::Track;

    #[test]
    fn frames_come_back_in_order_with_the_same_jpeg_as_encoding_inline() {
        let track = Track::builtin("lake").unwrap();
        let mut sim = Simulator::new(track, SimConfig::default());
        let mut renderer = Renderer::new();
        let mut inline = Vec::new();
        let mut encoder = FrameEncoder::<()>::spawn().unwrap();
        let mut out = Vec::new();
        for _ in 0..6 {
            let raw =
                sim.frame(&mut renderer, CameraRequest { jpeg: false, ..CameraRequest::ALL_JPEG });
            let center = raw.cameras.center.as_ref().unwrap();
            inline.push(encode_jpeg(&center.rgb, center.width, center.height));
            encoder.submit(raw, (), &mut |f, ()| out.push(f));
            for _ in 0..10 {
                sim.step(crate::sim::Controls { throttle: 1.0, ..Default::default() });
            }
        }
        encoder.finish(&mut |f, ()| out.push(f));
        assert_eq!(out.iter().map(|f| f.seq).collect::<Vec<_>>(), [0, 1, 2, 3, 4, 5]);
        for (f, want) in out.iter().zip(&inline) {
            assert_eq!(f.cameras.center.as_ref().unwrap().jpeg.as_deref(), Some(&want[..]));
            assert!(f.cameras.left.as_ref().unwrap().jpeg.is_some());
        }
    }
}
