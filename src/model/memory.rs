//! Keeps the network's large buffers in the process between batches.
//!
//! A training step at batch 100 allocates and frees activations and gradients of up to 28 MB
//! (the first layer's output). glibc serves those with `mmap` and hands them back with
//! `munmap` on free (or trims the heap top), so every batch faults its pages in again, zeroed,
//! and every `munmap` interrupts the other cores to flush their TLBs: 21 % of a `pitwall bench
//! --conv` run's CPU time was in the kernel. Raising the two thresholds to glibc's maximum
//! mapping size keeps freed buffers in the heap for the next batch (PyTorch's CPU allocator
//! caches for the same reason). Peak memory is unchanged; it is only not returned early.

/// Sets the allocator's thresholds (glibc only; elsewhere it does nothing). Call it once at
/// start-up, before threads allocate.
pub fn keep_large_buffers() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    #[expect(unsafe_code, reason = "glibc's mallopt has no safe binding in std")]
    {
        use std::ffi::c_int;
        // From glibc's malloc.h.
        const M_TRIM_THRESHOLD: c_int = -1;
        const M_MMAP_THRESHOLD: c_int = -3;
        // glibc's largest mmap threshold on 64-bit (4 MiB * sizeof(long)); larger buffers
        // are still mapped and unmapped.
        const MAX_MMAP_THRESHOLD: c_int = 32 << 20;
        unsafe extern "C" {
            fn mallopt(param: c_int, value: c_int) -> c_int;
        }
        // SAFETY: mallopt only changes allocator tuning parameters; both are documented
        // settings with in-range values. It returns 0 on failure, which leaves the defaults.
        unsafe {
            mallopt(M_MMAP_THRESHOLD, MAX_MMAP_THRESHOLD);
            mallopt(M_TRIM_THRESHOLD, 1 << 30);
        }
    }
}
