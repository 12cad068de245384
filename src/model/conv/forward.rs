//! The forward pass: `y[q][o] = elu(b[o] + Σ_r x[row_base(q) + tap_offset(r)] · w[o][r])`,
//! written NHWC (a row of `O` channels per output position), in tiles of 6 positions by 8, 12
//! or 16 channels or 3 by 24 (channels in 24-lane blocks as far as they go), the cores claiming
//! the output a few tiles at a time ([`super::claimed`]). The gradients' passes split their work
//! into fixed runs with the helpers here.

use std::mem::MaybeUninit;

use super::claimed::{CLAIM_MACS, claimed_split, claiming_threads};
use super::geometry::{Block, Dims, mixed_blocks, pack_weights};
use super::kernel::{LANES, MR, Offsets, rows_write};

/// Multiply-adds below which one more thread costs more than it saves in a pass cut into fixed
/// runs: handing work to a helper and waiting for it costs tens of microseconds, and a core
/// does about 20 million multiply-adds per millisecond. Measured on one frame's forward pass
/// when it was split so (2-core Xeon, medians of three alternating runs): 1.06 ms at 2 million
/// against 1.11 ms at 8 million; at 1 million, every layer on two threads was slower.
const MACS_PER_THREAD: usize = 1 << 21;

/// Threads for `macs` multiply-adds over `units` independent pieces of work.
fn threads_for(macs: usize, units: usize) -> usize {
    crate::threads::cores_for(macs, units, MACS_PER_THREAD)
}

/// Tasks per thread that a pass is cut into on a thread of rayon's pool. A shared machine
/// serves its cores unevenly (a core's other hyperthread busy, a virtual CPU descheduled), and
/// with one equal run per thread the faster thread then waits for the slower; with several
/// runs each, whichever thread is free takes the next. On 2 cores (`bench --conv --net-only`,
/// 8 rounds alternating 1, 4, 8 and 16 on a busy host) a training step's median was 190, 235,
/// 253 and 217 samples per second.
const TASKS_PER_THREAD: usize = 8;

/// The runs a pass of `macs` multiply-adds over `units` independent pieces is cut into, each
/// done by whichever thread is free: one per thread of [`threads_for`], or [`TASKS_PER_THREAD`]
/// per thread on a pool thread, but never one smaller than `MACS_PER_THREAD` (so small passes,
/// such as one frame's first and last layers, keep their split). Outside the pool the calling
/// thread only runs its own run and then waits on a lock (see `threads::on_pool`): there, more
/// runs than threads would put one more thread than there are cores to work.
pub(super) fn tasks_for(macs: usize, units: usize) -> usize {
    let threads = threads_for(macs, units);
    if threads < 2 || rayon::current_thread_index().is_none() {
        return threads;
    }
    // Never below `threads`: `threads_for` is at most `units` and `macs / MACS_PER_THREAD`.
    (threads * TASKS_PER_THREAD).min(units).min(macs / MACS_PER_THREAD)
}

/// Bytes of output a thread hands to the work at a time. Where the work needs zeros
/// ([`zeroed_split`]), the piece is zeroed right before: small enough to stay in the L1 and L2
/// caches between the two, so the kernels' stores hit lines the zeroing just brought in.
const PIECE_BYTES: usize = 32 << 10;

/// A vector of `len` values made by `work(first_unit, piece)` in `tasks` runs of whole units
/// of `unit_len` elements, spread over rayon's threads (the last run on the calling thread).
/// Each run is zeroed piece by piece, `units_per_piece` units at a time, right before `work`
/// fills the piece.
///
/// Zeroing on the calling thread before the work (as `vec![0.0; len]` does once freed memory
/// is reused, see `model::memory`) was about 12 ms of one core per training step. Zeroing a
/// whole run up front (14 MB a thread for the first layer's output) would leave it in memory,
/// not in cache, for the work to read back; piece by piece it is still in cache (the gain was
/// within the machine's noise when measured).
pub(super) fn zeroed_split(
    len: usize,
    unit_len: usize,
    tasks: usize,
    units_per_piece: usize,
    work: impl Fn(usize, &mut [f32]) + Sync,
) -> Vec<f32> {
    let zeroed = |first: usize, piece: &mut [MaybeUninit<f32>]| {
        for v in piece.iter_mut() {
            v.write(0.0);
        }
        // SAFETY: every element of the piece was initialised just above, and MaybeUninit<f32>
        // has f32's layout.
        #[expect(unsafe_code, reason = "MaybeUninit slices have no stable init cast")]
        let piece = unsafe { &mut *(std::ptr::from_mut(piece) as *mut [f32]) };
        work(first, piece);
    };
    // SAFETY: `zeroed` initialises every element of each piece.
    #[expect(unsafe_code, reason = "a split whose every piece is initialised")]
    unsafe {
        filled_split(len, unit_len, tasks, units_per_piece, zeroed)
    }
}

/// [`zeroed_split`] without the zeroing: `work` gets each piece uninitialised.
///
/// # Safety
/// `work` must write every element of every piece it is given (a panic in `work` is fine:
/// the vector is then never made).
#[expect(unsafe_code, reason = "its callers promise to initialise every piece")]
pub(super) unsafe fn filled_split(
    len: usize,
    unit_len: usize,
    tasks: usize,
    units_per_piece: usize,
    work: impl Fn(usize, &mut [MaybeUninit<f32>]) + Sync,
) -> Vec<f32> {
    let unit_len = unit_len.max(1);
    let mut out: Vec<f32> = Vec::with_capacity(len);
    let units = len / unit_len;
    let per_task = units.div_ceil(tasks.max(1)).max(1);
    let piece_len = units_per_piece.max(1) * unit_len;
    rayon::in_place_scope(|scope| {
        let spare = &mut out.spare_capacity_mut()[..len];
        let mut chunks = spare.chunks_mut(per_task * unit_len).enumerate().peekable();
        while let Some((t, chunk)) = chunks.next() {
            let work = &work;
            let mut run = move || {
                for (p, piece) in chunk.chunks_mut(piece_len).enumerate() {
                    work(t * per_task + p * piece_len / unit_len, piece);
                }
            };
            if chunks.peek().is_none() {
                run();
            } else {
                scope.spawn(move |_| run());
            }
        }
    });
    // SAFETY: the threads ran `work` on every piece, which initialised all `len` elements (the
    // chunks cover the spare capacity's first `len`), and the scope joined them.
    #[expect(unsafe_code, reason = "setting the length of a vector its threads filled")]
    unsafe {
        out.set_len(len);
    }
    out
}

/// Units of `unit_len` floats per piece of [`zeroed_split`] (at least one).
pub(super) fn units_per_piece(unit_len: usize) -> usize {
    (PIECE_BYTES / 4 / unit_len.max(1)).max(1)
}

/// One block of output channels with its packed weights and its bias as the initial sum.
#[derive(Debug, Clone)]
pub(super) struct Panel {
    block: Block,
    weights: Vec<f32>,
    bias: [f32; LANES],
}

/// The weights of a layer packed for [`forward_packed`]: they depend on the weight's sizes and
/// the input's layout, not on the batch or the image size.
pub(super) fn pack_panels(weight: &[f32], bias: &[f32], d: &Dims) -> Vec<Panel> {
    mixed_blocks(0, d.o)
        .into_iter()
        .map(|block| {
            let mut init = [0.0f32; LANES];
            init[..block.valid].copy_from_slice(&bias[block.start..block.start + block.valid]);
            Panel { block, weights: pack_weights(weight, d, block), bias: init }
        })
        .collect()
}

pub(super) fn forward(x: &[f32], weight: &[f32], bias: &[f32], elu: bool, d: &Dims) -> Vec<f32> {
    let taps = Offsets::new(d.tap_offsets());
    forward_packed(x, (&pack_panels(weight, bias, d), &taps), elu, d)
}

/// [`forward`] with the weights packed once by [`pack_panels`] and the tap offsets of `d`
/// (a loaded model's frozen layers, which keep both).
pub(super) fn forward_packed(
    x: &[f32],
    (panels, taps): (&[Panel], &Offsets),
    elu: bool,
    d: &Dims,
) -> Vec<f32> {
    let o = d.o;
    let row_macs = d.patch() * o;
    let threads = claiming_threads(d.rows() * row_macs, d.rows().div_ceil(MR));
    // Whole tiles per claim, so that only the last claim has a short tile.
    let rows_per_claim = (CLAIM_MACS / row_macs.max(1) / MR).max(1) * MR;
    let fill = |first: usize, chunk: &mut [MaybeUninit<f32>]| {
        let count = chunk.len() / o;
        let src_rows: Vec<usize> = d.row_bases(first).take(count).collect();
        let dst_rows: Vec<usize> = (0..count).map(|i| i * o).collect();
        for panel in panels {
            let b = panel.block;
            rows_write(
                b.width,
                x,
                &src_rows,
                taps,
                &panel.weights,
                &panel.bias,
                ((&mut chunk[b.start..]).into(), &dst_rows),
                (b.valid, elu),
            );
        }
    };
    // SAFETY: `fill` writes every element of its piece: each panel writes all of the piece's
    // `count` rows, and the panels' blocks cover the channels `0..o`, each writing its
    // `b.valid` lanes of every row.
    #[expect(unsafe_code, reason = "the forward pass writes its whole output")]
    unsafe {
        claimed_split(d.rows() * o, o, threads, rows_per_claim, fill)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn work_is_split_into_whole_units_covering_the_output() {
        let out = zeroed_split(7 * 3, 3, 2, 2, |first, chunk| {
            assert!(chunk.iter().all(|v| *v == 0.0), "each chunk starts zeroed");
            for (i, unit) in chunk.chunks_mut(3).enumerate() {
                unit.fill((first + i) as f32);
            }
        });
        let want: Vec<f32> = (0..7).flat_map(|u| [u as f32; 3]).collect();
        assert_eq!(out, want);
    }
}
