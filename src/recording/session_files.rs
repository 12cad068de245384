//! The writer thread's side of a session: its open files, one frame's writes in their crash-safe
//! order, the syncs that make them durable, and the loop that runs until the recorder closes.

use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use super::clock::Civil;
use super::schema::{ControlMode, FrameRecord, LogRow, frame_line};
use super::{DRIVING_LOG, FRAMES, IMG, LOCK, RecordingError};
use crate::sim::camera::{CameraId, encode_jpeg};
use crate::sim::{CameraImage, Controls, Frame};

/// How often the writer makes what it wrote durable, so that a power cut or a kernel panic loses
/// at most this much driving (in frame time, live or headless) instead of everything the page
/// cache held. On Linux one `syncfs`
/// flushes the images, the rows and the new directory entries together, one call whatever the
/// number of files (an fsync per image would cost an SD card's latency thirty times a second);
/// elsewhere the two row files are synced (images written since may be missing after a crash,
/// which readers report per frame).
pub const SYNC_EVERY: Duration = Duration::from_secs(1);

/// When the writer makes what it wrote durable (it always does when the recorder closes).
/// What a power cut or a kernel panic can lose is what was written since the last sync: at most
/// `every` of driving, or the lap in progress, whichever came later. A killed process loses
/// nothing either way: the frames are in the OS as soon as they are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SyncPolicy {
    /// Sync once this long has passed since the last sync (`Some(ZERO)`: after every frame;
    /// `None`: never on a timer).
    pub every: Option<Duration>,
    /// Sync on the first frame of every new lap.
    pub at_laps: bool,
}

impl Default for SyncPolicy {
    /// Every [`SYNC_EVERY`] and at every lap.
    fn default() -> Self {
        Self { every: Some(SYNC_EVERY), at_laps: true }
    }
}

/// One frame to record.
#[derive(Debug, Clone, Default)]
pub struct RecordedFrame {
    /// Seconds since this recorder started (a resumed session continues its own clock).
    pub t: f64,
    /// JPEG bytes of the center, left and right cameras, each optional.
    pub jpeg: [Option<Arc<[u8]>>; 3],
    /// Who drove.
    pub control: ControlMode,
    /// The expert's command, when the expert gave one.
    pub expert: Option<Controls>,
    /// The model's prediction, when a model ran.
    pub model: Option<Controls>,
    /// The command sent to the simulator (the `driving_log.csv` label, except on DAgger
    /// frames, whose label is the expert's command).
    pub executed: Controls,
    /// Speed, mph.
    pub speed_mph: f64,
    /// Laps completed, when known.
    pub lap: Option<u32>,
    /// Built-in sim truth: offset from the centerline, m.
    pub lateral_offset_m: Option<f64>,
    /// Built-in sim truth: beyond an edge line.
    pub off_edge: Option<bool>,
    /// Built-in sim truth: collided since the previous frame.
    pub collision: Option<bool>,
    /// The intervention the frame belongs to, while the expert has taken over.
    pub intervention: Option<u32>,
    /// The file of the model that ran on the frame (a session can change models midway).
    pub model_file: Option<Arc<str>>,
    /// Built-in sim truth: distance along the lap, m.
    pub s_m: Option<f64>,
}

impl RecordedFrame {
    /// The frame's label for `driving_log.csv`: the executed command, or on a DAgger frame the
    /// expert's.
    pub fn label(&self) -> Controls {
        match (self.control, self.expert) {
            (ControlMode::Dagger, Some(expert)) => expert,
            _ => self.executed,
        }
    }

    /// A simulator frame driven with `executed`; images without JPEG bytes are encoded here.
    pub fn from_sim(frame: &Frame, control: ControlMode, executed: Controls) -> Self {
        let jpeg = |image: &Option<CameraImage>| {
            image.as_ref().map(|i| match &i.jpeg {
                Some(bytes) => bytes.clone(),
                None => encode_jpeg(&i.rgb, i.width, i.height),
            })
        };
        let c = &frame.cameras;
        Self {
            t: frame.t,
            jpeg: [jpeg(&c.center), jpeg(&c.left), jpeg(&c.right)],
            control,
            expert: (control != ControlMode::Autonomous).then_some(executed),
            model: None,
            executed,
            speed_mph: frame.speed_mph,
            lap: frame.truth.map(|t| t.lap),
            lateral_offset_m: frame.truth.map(|t| t.lateral_offset_m),
            off_edge: frame.truth.map(|t| t.off_edge),
            collision: frame.truth.map(|t| t.collision),
            intervention: None,
            model_file: None,
            s_m: frame.truth.map(|t| t.s),
        }
    }
}

/// What the writer has done so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct RecorderStatus {
    /// Frames in the session, including those of earlier runs when resumed.
    pub frames: u64,
    /// Bytes written by this recorder (images and rows).
    pub bytes: u64,
    /// Seconds the writer thread spent writing (its load: busy seconds per recorded second).
    pub busy_s: f64,
    /// Frames known to be on disk: written and synced (see [`SyncPolicy`]). The frames after
    /// them survive a killed process but not a power cut or a kernel panic.
    pub durable_frames: u64,
}

/// Reports from the writer thread.
#[derive(Debug, Clone, PartialEq)]
pub enum RecorderEvent {
    /// A frame was written.
    Progress(RecorderStatus),
    /// Writing failed and recording stopped; the message names the file.
    Failed(String),
    /// The recorder was closed cleanly.
    Finished(RecorderStatus),
}

/// Where the writer thread reports to (the TUI passes a closure that forwards to its channel).
pub type EventSink = Box<dyn FnMut(RecorderEvent) + Send>;

/// The open files of a session and the writer's position in it.
pub(super) struct SessionFiles {
    dir: PathBuf,
    log: File,
    log_len: u64,
    sidecar: File,
    sidecar_len: u64,
    started_unix_ms: i64,
    t_offset: f64,
    pub(super) lap_offset: u32,
    last_ms: i64,
    status: RecorderStatus,
    /// The session time of the frame at which the files were last made durable: the timer
    /// counts driving (frame times), so what a power cut can lose is a stated stretch of the
    /// drive whether it ran live or headless.
    last_sync_t: f64,
    /// The lap of the last frame written, to sync when a lap completes.
    last_lap: Option<u32>,
    sync: SyncPolicy,
}

impl SessionFiles {
    pub(super) fn open(
        dir: &Path,
        started_unix_ms: i64,
        frames: u64,
        t_offset: f64,
        sync: SyncPolicy,
    ) -> Result<Self, RecordingError> {
        let append = |name: &str| -> Result<(File, u64), RecordingError> {
            let path = dir.join(name);
            let f = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .map_err(RecordingError::io(&path))?;
            let len = f.metadata().map_err(RecordingError::io(&path))?.len();
            Ok((f, len))
        };
        let (log, log_len) = append(DRIVING_LOG)?;
        let (sidecar, sidecar_len) = append(FRAMES)?;
        Ok(Self {
            dir: dir.to_owned(),
            log,
            log_len,
            sidecar,
            sidecar_len,
            started_unix_ms,
            t_offset,
            lap_offset: 0,
            last_ms: i64::MIN,
            status: RecorderStatus { frames, durable_frames: frames, ..RecorderStatus::default() },
            last_sync_t: t_offset,
            last_lap: None,
            sync,
        })
    }

    fn write(&mut self, frame: &RecordedFrame) -> Result<(), RecordingError> {
        let t = self.t_offset + frame.t.max(0.0);
        // Image names must be unique and increasing even if two frames share a millisecond.
        let ms = (self.started_unix_ms + (t * 1000.0).round() as i64).max(self.last_ms + 1);
        let stamp = Civil::from_unix_ms(ms).stamp();
        let mut written: Vec<PathBuf> = Vec::new();
        let result = self.write_parts(frame, t, &stamp, &mut written);
        if result.is_err() {
            for path in &written {
                let _ = std::fs::remove_file(path);
            }
            // Put both files back to the last whole frame; if even that fails, readers still
            // drop the torn line.
            let _ = self.sidecar.set_len(self.sidecar_len);
            let _ = self.log.set_len(self.log_len);
        } else {
            self.last_ms = ms;
        }
        result
    }

    fn write_parts(
        &mut self,
        frame: &RecordedFrame,
        t: f64,
        stamp: &str,
        written: &mut Vec<PathBuf>,
    ) -> Result<(), RecordingError> {
        let mut names: [String; 3] = Default::default();
        let mut bytes = 0u64;
        for ((camera, jpeg), name) in CameraId::ALL.iter().zip(&frame.jpeg).zip(&mut names) {
            let Some(jpeg) = jpeg else { continue };
            let file = format!("{}_{stamp}.jpg", camera.name());
            let path = self.dir.join(IMG).join(&file);
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
                .map_err(RecordingError::io(&path))?;
            written.push(path.clone());
            f.write_all(jpeg).map_err(RecordingError::io(&path))?;
            bytes += jpeg.len() as u64;
            *name = format!("{IMG}/{file}");
        }
        let record = self.record(frame, t);
        let side_line = frame_line(&record);
        self.sidecar
            .write_all(side_line.as_bytes())
            .map_err(RecordingError::io(self.dir.join(FRAMES)))?;
        let [center, left, right] = names;
        let label = frame.label();
        let log_line = LogRow {
            center,
            left,
            right,
            steering: label.steering,
            throttle: label.throttle,
            brake: label.brake,
            speed: frame.speed_mph,
        }
        .to_line();
        self.log
            .write_all(log_line.as_bytes())
            .map_err(RecordingError::io(self.dir.join(DRIVING_LOG)))?;
        self.sidecar_len += side_line.len() as u64;
        self.log_len += log_line.len() as u64;
        self.status.frames += 1;
        self.status.bytes += bytes + (side_line.len() + log_line.len()) as u64;
        Ok(())
    }

    fn record(&self, frame: &RecordedFrame, t: f64) -> FrameRecord {
        FrameRecord {
            frame: self.status.frames,
            t: (t * 1000.0).round() / 1000.0,
            lap: frame.lap.map(|lap| lap + self.lap_offset),
            control: frame.control,
            expert_steering: frame.expert.map(|c| c.steering),
            expert_throttle: frame.expert.map(|c| c.throttle),
            expert_brake: frame.expert.map(|c| c.brake),
            model_steering: frame.model.map(|c| c.steering),
            model_throttle: frame.model.map(|c| c.throttle),
            steering: frame.executed.steering,
            throttle: frame.executed.throttle,
            brake: frame.executed.brake,
            speed_mph: frame.speed_mph,
            lateral_offset_m: frame.lateral_offset_m,
            off_edge: frame.off_edge,
            collision: frame.collision,
            intervention: frame.intervention,
            model_file: frame.model_file.as_deref().map(str::to_owned),
            s_m: frame.s_m.map(|s| (s * 100.0).round() / 100.0),
        }
    }

    /// Makes every frame written so far durable when the policy says: once its period has
    /// passed since the last time, and when `frame` is the first of a new lap (a completed lap
    /// is the unit a user counts, and the study's budgets are in laps).
    fn sync_when_due(&mut self, frame: &RecordedFrame) -> Result<(), RecordingError> {
        let lap_done = frame.lap.is_some() && self.last_lap.is_some() && frame.lap != self.last_lap;
        self.last_lap = frame.lap;
        let t = self.t_offset + frame.t.max(0.0);
        let timer_due =
            self.sync.every.is_some_and(|every| t - self.last_sync_t >= every.as_secs_f64() - 1e-9);
        let due = timer_due || (lap_done && self.sync.at_laps);
        if !due {
            return Ok(());
        }
        #[cfg(any(target_os = "linux", target_os = "android"))]
        rustix::fs::syncfs(&self.log)
            .map_err(|e| RecordingError::Io { path: self.dir.clone(), source: e.into() })?;
        #[cfg(not(any(target_os = "linux", target_os = "android")))]
        {
            self.log.sync_data().map_err(RecordingError::io(self.dir.join(DRIVING_LOG)))?;
            self.sidecar.sync_data().map_err(RecordingError::io(self.dir.join(FRAMES)))?;
        }
        self.status.durable_frames = self.status.frames;
        self.last_sync_t = t;
        Ok(())
    }

    fn close(&mut self) -> Result<(), RecordingError> {
        self.log.sync_all().map_err(RecordingError::io(self.dir.join(DRIVING_LOG)))?;
        self.sidecar.sync_all().map_err(RecordingError::io(self.dir.join(FRAMES)))?;
        self.status.durable_frames = self.status.frames;
        match std::fs::remove_file(self.dir.join(LOCK)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                Err(RecordingError::Io { path: self.dir.join(LOCK), source: e })
            }
            _ => Ok(()),
        }
    }
}

pub(super) fn write_loop(
    mut files: SessionFiles,
    rx: &Receiver<RecordedFrame>,
    mut sink: EventSink,
) -> Result<RecorderStatus, RecordingError> {
    for frame in rx {
        let started = Instant::now();
        let result = files.write(&frame).and_then(|()| files.sync_when_due(&frame));
        files.status.busy_s += started.elapsed().as_secs_f64();
        if let Err(e) = result {
            sink(RecorderEvent::Failed(format!("recording stopped: {e}")));
            // The lock stays: the session is still consistent and can be resumed.
            return Err(e);
        }
        sink(RecorderEvent::Progress(files.status));
    }
    let started = Instant::now();
    let closed = files.close();
    files.status.busy_s += started.elapsed().as_secs_f64();
    match closed {
        Ok(()) => {
            sink(RecorderEvent::Finished(files.status));
            Ok(files.status)
        }
        Err(e) => {
            sink(RecorderEvent::Failed(format!("closing the recording: {e}")));
            Err(e)
        }
    }
}
