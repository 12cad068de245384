//! What the loop records when asked to, for tests and benchmarks: keys, review draws, each
//! tick's lag, each screen's hand-over, drawing and write, where each driving key's time went,
//! and the frames the recorder could not take.

/// What the loop did, for tests and benchmarks: when keys arrived, what each review draw
/// showed, how late each tick was handled, how long each redraw took, where each driving
/// key's time went, and the frames the recorder could not take.
#[derive(Debug, Clone)]
pub struct Trace {
    /// Record keys, review draws and ticks too (a long run leaves them out: ticks come 100 a
    /// second, and the trace would grow the memory it is there to watch).
    pub every_event: bool,
    /// Stamps of key events, seconds.
    pub keys: Vec<f64>,
    /// One entry per review screen that reached the terminal.
    pub draws: Vec<Drawn>,
    /// One entry per tick handled.
    pub ticks: Vec<TickSeen>,
    /// Every screen's hand-over on the loop's thread (the state's snapshot given to the
    /// painter): when it finished and how long it took, seconds. The loop's whole share of a
    /// screen, and so the longest a key can wait behind one.
    pub handovers: Vec<(f64, f64)>,
    /// Every redraw, on the painter's thread: when the screen was drawn from its snapshot and
    /// how long that took, seconds.
    pub redraws: Vec<(f64, f64)>,
    /// Every redraw's CPU time on the painter's thread, where the OS tells it: when it finished
    /// and the seconds. Beside `redraws`, whose wall time also holds any time the thread was
    /// not running, it says whether a slow redraw worked longer or waited.
    pub redraw_cpu: Vec<(f64, f64)>,
    /// Every write of a drawn screen to the terminal, on the painter's thread: when it finished
    /// and how long it took, seconds: the terminal taking what changed.
    pub paints: Vec<(f64, f64)>,
    /// Snapshots the painter skipped because a newer one came before it could draw them.
    pub paints_skipped: u64,
    /// Frames the recorder was too far behind to take.
    pub frames_not_recorded: u64,
    /// Every key whose command carried its input time to the simulator: where its time in the
    /// loop went.
    pub key_waits: Vec<KeyWait>,
}

/// Where one key's time in the loop went, in seconds on the events' clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyWait {
    /// Its stamp.
    pub t: f64,
    /// When the loop woke for the batch of events it came in.
    pub woke: f64,
    /// When the loop took it from the channel.
    pub dequeued: f64,
    /// When the app had updated on it.
    pub updated: f64,
    /// When the command carrying its input time went to the simulator's thread (where the
    /// key-to-simulator latency ends).
    pub sent: f64,
    /// The hand-over in progress at its stamp, if one was: how long that hand-over took.
    pub behind_handover_s: Option<f64>,
    /// Events handled before it in the same batch.
    pub queued_before: u32,
}

impl Default for Trace {
    fn default() -> Self {
        Self::with_events(true)
    }
}

impl Trace {
    /// Timings only, with room for `seconds` of them: what a long run records. The room is
    /// made, and its memory made resident, up front, so that the trace does not grow the memory
    /// a long run watches: up to 31 draws a second (the drive screen's 30 and a spare) and 10
    /// driving keys.
    pub fn timings_for(seconds: f64) -> Self {
        let seconds = seconds.max(0.0);
        let draws = (seconds * 31.0) as usize;
        let no_key = KeyWait {
            t: 0.0,
            woke: 0.0,
            dequeued: 0.0,
            updated: 0.0,
            sent: 0.0,
            behind_handover_s: None,
            queued_before: 0,
        };
        Self {
            handovers: resident_vec(draws, (0.0, 0.0)),
            redraws: resident_vec(draws, (0.0, 0.0)),
            redraw_cpu: resident_vec(draws, (0.0, 0.0)),
            paints: resident_vec(draws, (0.0, 0.0)),
            key_waits: resident_vec((seconds * 10.0) as usize, no_key),
            ..Self::with_events(false)
        }
    }

    fn with_events(every_event: bool) -> Self {
        Self {
            every_event,
            keys: Vec::new(),
            draws: Vec::new(),
            ticks: Vec::new(),
            handovers: Vec::new(),
            redraws: Vec::new(),
            redraw_cpu: Vec::new(),
            paints: Vec::new(),
            paints_skipped: 0,
            frames_not_recorded: 0,
            key_waits: Vec::new(),
        }
    }
}

/// An empty vector with room for `capacity` values whose memory is already resident: each
/// place is written once with `fill` first, since a fresh allocation's pages only count in the
/// resident memory when first written. A run that watches its resident memory grow keeps its
/// own samples in these, so that the samples do not show as growth.
pub fn resident_vec<T: Copy>(capacity: usize, fill: T) -> Vec<T> {
    let mut values = vec![fill; capacity];
    values.clear();
    values
}

/// CPU seconds the calling thread has used, where the OS keeps the count (Linux); `None`
/// elsewhere.
pub fn thread_cpu_seconds() -> Option<f64> {
    #[cfg(any(target_os = "linux", target_os = "android"))]
    {
        let t = rustix::time::clock_gettime(rustix::time::ClockId::ThreadCPUTime);
        Some(t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9)
    }
    #[cfg(not(any(target_os = "linux", target_os = "android")))]
    {
        None
    }
}

/// One review screen on the terminal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drawn {
    /// When its write to the terminal finished, seconds on the events' clock.
    pub t: f64,
    /// The frame on screen.
    pub cursor: usize,
    /// Whether its center image was decoded (not "loading…").
    pub image: bool,
}

/// One tick, as the loop handled it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickSeen {
    /// Its stamp, seconds.
    pub t: f64,
    /// Seconds from its stamp to its handling: a backlog shows here.
    pub lag_s: f64,
    /// The screen on show.
    pub screen: &'static str,
}
