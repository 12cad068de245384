//! How many threads the kernels use: candle's matrix-multiply count fixed once at start-up,
//! `--threads` for the whole process, and a cap per thread for jobs run side by side.
//!
//! candle 0.11 asks for its thread count on every matrix multiply: unless `RAYON_NUM_THREADS` is
//! set, that count is the number of physical cores, which the `num_cpus` crate finds by parsing
//! `/proc/cpuinfo` again each time. The dense head makes 4 matrix multiplies per inference and
//! 12 per training step; at about 40 microseconds a read, that was 9 % of a one-frame inference
//! (1.63 against 1.48 ms in `pitwall bench --conv --net-only`). Setting the variable to the
//! count candle itself chose keeps the same number of threads and skips the reads.

/// Sets `RAYON_NUM_THREADS` to candle's own choice unless the user set it. Call it first thing
/// in `main`, before any thread starts: changing the environment is unsound while another
/// thread might read it.
pub fn fix_matmul_threads() {
    if std::env::var_os("RAYON_NUM_THREADS").is_some() {
        return;
    }
    let threads = candle_core::utils::get_num_threads();
    // SAFETY: called at the start of `main`, before the program starts any thread, so nothing
    // reads the environment concurrently.
    #[expect(unsafe_code, reason = "std::env::set_var is unsafe since the 2024 edition")]
    unsafe {
        std::env::set_var("RAYON_NUM_THREADS", threads.to_string());
    }
}

/// The variable that caps the cores pitwall's own kernels use (the convolution's threads); the
/// study runner sets it, with `RAYON_NUM_THREADS`, for each cell it starts, so that N cells
/// share the machine's cores instead of each taking them all.
pub const THREADS_VAR: &str = "PITWALL_THREADS";

/// The cores pitwall's kernels may use: the cap of [`with_cores`] on this thread, else
/// `PITWALL_THREADS` when set to a positive number (what `--threads` sets), else what the OS
/// makes available to this process (its affinity and CPU quota included).
pub fn cores() -> usize {
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    let process = || {
        *CORES.get_or_init(|| {
            std::env::var(THREADS_VAR)
                .ok()
                .and_then(|v| v.trim().parse::<usize>().ok())
                .filter(|n| *n > 0)
                .unwrap_or_else(|| {
                    std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
                })
        })
    };
    THREAD_CAP.with(std::cell::Cell::get).unwrap_or_else(process)
}

/// Threads for `work` (any unit of cost) over `pieces` independent pieces: as many of
/// [`cores`] as each get at least `work_per_thread` and a piece, and always one.
pub fn cores_for(work: usize, pieces: usize, work_per_thread: usize) -> usize {
    cores().min(pieces).min(work / work_per_thread.max(1)).max(1)
}

thread_local! {
    static THREAD_CAP: std::cell::Cell<Option<usize>> = const { std::cell::Cell::new(None) };
}

/// Runs `work` with [`cores`] answering `n` (at least 1) on this thread: for jobs that run side
/// by side in one process (a sweep's speeds), so that together they use the cores once.
pub fn with_cores<R>(n: usize, work: impl FnOnce() -> R) -> R {
    // Restored on unwind too, so a panicking job cannot leave its cap on a pooled thread.
    struct Restore(Option<usize>);
    impl Drop for Restore {
        fn drop(&mut self) {
            THREAD_CAP.with(|cap| cap.set(self.0));
        }
    }
    let before = THREAD_CAP.with(|cap| cap.replace(Some(n.max(1))));
    let _restore = Restore(before);
    work()
}

/// The cores a program's workers may use beside a thread that a person waits on (the terminal
/// UI's event loop): all but one, and at least one. When the simulator's renderer and the
/// network take every core for a few milliseconds each frame, a key that arrives then waits for
/// one of them to finish its slice (1 to 2 ms on two cores, against a tenth of a millisecond
/// with a core free); at 10 frames a second they have the time to spare.
pub fn cores_beside_loop() -> usize {
    cores().saturating_sub(1).max(1)
}

/// Starts a thread named `name` that keeps the calling thread's cap of [`with_cores`] (a cap is
/// per thread, so a plain spawn would see every core): for workers that a capped thread starts.
pub fn spawn_keeping_cores<T: Send + 'static>(
    name: &str,
    work: impl FnOnce() -> T + Send + 'static,
) -> std::io::Result<std::thread::JoinHandle<T>> {
    let n = cores();
    std::thread::Builder::new().name(name.into()).spawn(move || with_cores(n, work))
}

/// Runs `work` on one of rayon's pool threads, keeping this thread's cap of [`with_cores`],
/// when the kernels would use more than one core: for a long computation that alternates
/// between one-core work and the kernels' split over the cores (an evaluation's frames).
///
/// The renderer and the convolution hand a share of each pass to a pool thread and wait for
/// it. A thread outside the pool waits on a lock the helper must wake it from, and on a
/// virtual machine that wake-up took about as long as the helper's share of a one-frame
/// convolution, so two cores ran it no faster than one. A pool thread waits by looking for
/// work instead, and finds the helper done in time.
///
/// The pool needs a thread to spare for the helpers: with fewer pool threads than [`cores`]
/// (a `RAYON_NUM_THREADS` below the cap), `work` stays on this thread.
pub fn on_pool<R: Send>(work: impl FnOnce() -> R + Send) -> R {
    let n = cores();
    let pooled = rayon::current_thread_index().is_some();
    if n < 2 || pooled || rayon::current_num_threads() < n {
        return work();
    }
    rayon::scope(move |_| with_cores(n, work))
}

/// Fixes the thread count of every kernel for the whole process (`--threads N`): pitwall's own
/// and candle's matrix multiplies. Call it before any thread starts, as
/// [`fix_matmul_threads`].
pub fn set_process_threads(n: usize) {
    let n = n.max(1).to_string();
    // SAFETY: called from `cli::main` right after the arguments are parsed, before the program
    // starts any thread, so nothing reads the environment concurrently.
    #[expect(unsafe_code, reason = "std::env::set_var is unsafe since the 2024 edition")]
    unsafe {
        std::env::set_var(THREADS_VAR, &n);
        std::env::set_var("RAYON_NUM_THREADS", &n);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_loop_keeps_one_core_and_the_workers_keep_at_least_one() {
        assert_eq!(with_cores(8, cores_beside_loop), 7);
        assert_eq!(with_cores(2, cores_beside_loop), 1);
        assert_eq!(with_cores(1, cores_beside_loop), 1);
    }

    #[test]
    fn work_moved_to_the_pool_keeps_its_cap_and_its_result() {
        let (cap, on_pool_thread) =
            with_cores(2, || on_pool(|| (cores(), rayon::current_thread_index().is_some())));
        assert_eq!(cap, 2);
        // Moved only when the pool has a thread to spare for the helpers.
        assert_eq!(on_pool_thread, rayon::current_num_threads() >= 2);
        let (cap, on_pool_thread) =
            with_cores(1, || on_pool(|| (cores(), rayon::current_thread_index().is_some())));
        assert_eq!((cap, on_pool_thread), (1, false), "one core needs no helper");
    }

    #[test]
    fn a_thread_started_under_a_cap_keeps_it_and_a_plain_one_does_not() {
        let kept = with_cores(3, || spawn_keeping_cores("kept", cores));
        assert_eq!(kept.unwrap().join().unwrap(), 3);
        let plain = with_cores(3, || std::thread::spawn(cores));
        assert_eq!(plain.join().unwrap(), cores(), "a cap crossed a plain spawn");
    }
}
