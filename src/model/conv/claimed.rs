//! A pass's output made in small pieces that its threads claim one at a time from a shared
//! counter, so that a thread that starts late or runs slower does less of the work instead of
//! holding the others up.
//!
//! A fixed split (one run per thread) finishes when the slowest run does. On a shared machine
//! the two halves of one frame's layer are rarely equal: a pool thread first has to wake and
//! find the work (tens of microseconds, against a few hundred for its half), and the two cores
//! do not run at the same speed (one thread's half took 30 % longer than the other's in a
//! trace of one frame's second layer). With pieces claimed as the threads come free, each takes
//! what it has the time for.

use std::mem::MaybeUninit;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Multiply-adds a claim is worth, about ten microseconds of one core: small enough that a
/// frame's layer is cut into tens of claims, large enough that taking one (an atomic add on
/// a line the other core also writes) costs little.
pub(super) const CLAIM_MACS: usize = 1 << 18;

/// Multiply-adds below which one more claiming thread costs more than it saves. With claims,
/// a helper that comes late only does less, so the bar is lower than for a fixed split:
/// splitting one frame's last two layers (2.1 and 1.4 million multiply-adds) took them from
/// 0.22 and 0.16 ms to 0.12 and 0.09 ms (medians, 2 cores); half this bar was no better.
const MACS_PER_THREAD: usize = 1 << 19;

/// Threads for a claimed pass of `macs` multiply-adds over `units` pieces at most.
pub(super) fn claiming_threads(macs: usize, units: usize) -> usize {
    crate::threads::cores_for(macs, units, MACS_PER_THREAD)
}

/// The start of an output buffer, shared with the threads that write its claims.
#[derive(Clone, Copy)]
struct Base(*mut MaybeUninit<f32>);

// SAFETY: the threads only write the disjoint pieces that they claim (see `claimed_split`), and
// the scope joins them before the buffer is read.
#[expect(unsafe_code, reason = "a pointer shared by threads that write disjoint pieces")]
unsafe impl Send for Base {}
// SAFETY: as for `Send`.
#[expect(unsafe_code, reason = "a pointer shared by threads that write disjoint pieces")]
unsafe impl Sync for Base {}

impl Base {
    /// The `len` elements from `at`.
    ///
    /// # Safety
    /// They must lie in the buffer, and no other reference to any of them may be alive while
    /// the slice is.
    #[expect(unsafe_code, reason = "a piece of the shared output")]
    #[expect(clippy::mut_from_ref, reason = "the caller promises the piece is not shared")]
    unsafe fn piece(&self, at: usize, len: usize) -> &mut [MaybeUninit<f32>] {
        // SAFETY: as the caller promises.
        unsafe { std::slice::from_raw_parts_mut(self.0.add(at), len) }
    }
}

/// A vector of `len` values made by `work(first_unit, piece)` over pieces of `units_per_claim`
/// units of `unit_len` elements (the last piece shorter), which `threads` threads (this one and
/// `threads - 1` of rayon's) claim in order until none is left.
///
/// # Safety
/// `work` must write every element of every piece it is given (a panic in `work` is fine: the
/// vector is then never made).
#[expect(unsafe_code, reason = "its callers promise to initialise every piece")]
pub(super) unsafe fn claimed_split(
    len: usize,
    unit_len: usize,
    threads: usize,
    units_per_claim: usize,
    work: impl Fn(usize, &mut [MaybeUninit<f32>]) + Sync,
) -> Vec<f32> {
    let unit_len = unit_len.max(1);
    assert_eq!(len % unit_len, 0, "a split's length is whole units");
    let units_per_claim = units_per_claim.max(1);
    let units = len / unit_len;
    let claims = units.div_ceil(units_per_claim);
    let mut out: Vec<f32> = Vec::with_capacity(len);
    let base = Base(out.spare_capacity_mut().as_mut_ptr());
    let next = AtomicUsize::new(0);
    let run = || {
        loop {
            // Relaxed: the counter only hands out indices; the scope's join orders the writes.
            let claim = next.fetch_add(1, Ordering::Relaxed);
            if claim >= claims {
                break;
            }
            let first = claim * units_per_claim;
            let count = units_per_claim.min(units - first);
            // SAFETY: each claim index is handed out once, so the pieces are disjoint, and
            // `first + count <= units` keeps each within the first `len` elements of the
            // capacity, which the vector owns until the scope below has joined every thread.
            #[expect(unsafe_code, reason = "a claimed piece of the shared output")]
            let piece = unsafe { base.piece(first * unit_len, count * unit_len) };
            work(first, piece);
        }
    };
    rayon::in_place_scope(|scope| {
        for _ in 1..threads.min(claims) {
            scope.spawn(|_| run());
        }
        run();
    });
    // SAFETY: the claims cover units `0..units`, that is the first `len` elements (`len` is
    // whole units, checked above), `work` initialised each piece, and the scope joined the
    // threads that wrote them.
    #[expect(unsafe_code, reason = "setting the length of a vector its threads filled")]
    unsafe {
        out.set_len(len);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_unit_is_claimed_once_whatever_the_threads() {
        for (units, per_claim, threads) in [(7, 2, 2), (7, 3, 4), (1, 5, 2), (64, 6, 1)] {
            // SAFETY: the closure writes every element of each piece.
            #[expect(unsafe_code, reason = "testing the split")]
            let out = unsafe {
                claimed_split(units * 3, 3, threads, per_claim, |first, piece| {
                    assert!(piece.len() <= per_claim * 3, "a claim is at most its size");
                    for (i, unit) in piece.chunks_mut(3).enumerate() {
                        for v in unit {
                            v.write((first + i) as f32);
                        }
                    }
                })
            };
            let want: Vec<f32> = (0..units).flat_map(|u| [u as f32; 3]).collect();
            assert_eq!(out, want, "{units} units, {per_claim} a claim, {threads} threads");
        }
    }
}
