//! The "frame-loader" thread: decodes the camera images of the frames review asks for, newest
//! request first, and hands them to its sink. A request replaces the one before it, so
//! scrubbing fast never queues stale decodes behind the frame on screen.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};
use std::thread::JoinHandle;

use crate::tui::widgets::camera::CameraView;

/// One camera of one frame, as review shows it.
#[derive(Debug, Clone, PartialEq)]
pub enum ImageSlot {
    /// The row names no image for this camera (center-only sessions).
    Absent,
    /// The row names an image that is not on disk.
    Missing(String),
    /// Decoded.
    Loaded(CameraView),
    /// On disk but unreadable; the message names the file.
    Failed(String),
}

/// The decoded images of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedFrame {
    /// Frame index in the session.
    pub index: usize,
    /// Center, left, right.
    pub images: [ImageSlot; 3],
}

/// What to decode for one frame: each camera's file and whether it exists.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadRequest {
    /// Frame index.
    pub index: usize,
    /// Center, left, right: the path, and whether the file was there when the session opened.
    pub files: [Option<(PathBuf, bool)>; 3],
}

/// Handle to the loader thread.
#[derive(Debug)]
pub struct FrameLoader {
    tx: Sender<Vec<LoadRequest>>,
    handle: JoinHandle<()>,
}

impl FrameLoader {
    /// Starts the thread; each decoded frame goes to `sink`, which returns false once nobody
    /// listens (the thread then ends).
    pub fn spawn(sink: impl FnMut(LoadedFrame) -> bool + Send + 'static) -> std::io::Result<Self> {
        let (tx, rx) = channel();
        let handle = std::thread::Builder::new()
            .name("frame-loader".into())
            .spawn(move || serve(&rx, sink))?;
        Ok(Self { tx, handle })
    }

    /// Replaces whatever is still queued with `requests`, in priority order.
    pub fn request(&self, requests: Vec<LoadRequest>) {
        let _ = self.tx.send(requests);
    }

    /// Ends the thread after the decode in progress and waits for it.
    pub fn stop(self) {
        drop(self.tx);
        let _ = self.handle.join();
    }
}

fn serve(rx: &Receiver<Vec<LoadRequest>>, mut sink: impl FnMut(LoadedFrame) -> bool) {
    let mut queue: Vec<LoadRequest> = Vec::new();
    loop {
        if queue.is_empty() {
            match rx.recv() {
                Ok(q) => queue = q,
                Err(_) => return,
            }
        }
        // A newer request wins over the rest of this one; a closed channel ends the queue too.
        loop {
            match rx.try_recv() {
                Ok(newer) => queue = newer,
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => return,
            }
        }
        if queue.is_empty() {
            continue;
        }
        let next = queue.remove(0);
        let frame = LoadedFrame { index: next.index, images: next.files.map(|f| load(f.as_ref())) };
        if !sink(frame) {
            return;
        }
    }
}

/// Decodes one camera file.
pub fn load(file: Option<&(PathBuf, bool)>) -> ImageSlot {
    let Some((path, present)) = file else { return ImageSlot::Absent };
    if !present {
        return ImageSlot::Missing(format!("{} is missing", path.display()));
    }
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => return ImageSlot::Missing(format!("{}: {e}", path.display())),
    };
    match image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg) {
        Ok(img) => {
            let rgb = img.to_rgb8();
            ImageSlot::Loaded(CameraView {
                seq: 0,
                width: rgb.width(),
                height: rgb.height(),
                rgb: Arc::from(rgb.into_raw()),
            })
        }
        Err(e) => ImageSlot::Failed(format!("{}: not a readable JPEG ({e})", path.display())),
    }
}
