//! The two GEMM micro-kernels every pass of the convolution is made of, each computing a tile
//! of up to [`MR`] rows by 8, 12, 16 or 24 lanes in registers:
//!
//! - [`rows_tile`]: `tile[i][l] = init[l] + Σ_k src[rows[i] + taps[k]] · panel[k·width + l]`.
//!   Each row has its own start in `src` and the reduction walks a table of offsets, so the
//!   rows of the forward pass read the input image in place (no im2col) and the input
//!   gradient's rows read the output gradient (`taps` = `0..O`).
//! - [`cols_tile`]: `tile[i][l] += Σ_j src[bases[j] + offs[i]] · g[j·g_stride + l]`: the weight
//!   gradient, a reduction over output positions `j` of input patch elements against the output
//!   gradient's channels.
//!
//! With AVX2 and FMA (detected at run time) the tile lives in `ymm` accumulators: 6 rows of
//! two 8-lane vectors (12 accumulators, 2 weight vectors and a broadcast: 15 of the 16
//! registers), one broadcast per row and one multiply-add per vector. An 8-lane tile (6
//! multiply-adds for 8 loads) is only the tail of a row of channels; channel counts that are
//! multiples of 24 use 3 rows of three vectors instead (4 rows would need all 16 registers,
//! and LLVM then spills an accumulator: measured slower). A 12-lane tile is 6 rows of an
//! 8-lane and a 4-lane (`xmm`) vector, which Zen 1 multiplies in half the time of a full one
//! (36 channels: 24 + 12, not 24 + 16 with a tenth of the work on padding). Elsewhere the
//! same loops run portably (the compiler vectorises them for the baseline target).
//!
//! The safe entry points check every index the kernels will touch before the unchecked loops,
//! and panic when one is out of bounds.
//!
//! pitwall's convolution (`pitwall::model::conv`) is the only caller. The kernels are a crate
//! of their own so that a debug or test build can compile them optimised and without debug
//! assertions (the project's `Cargo.toml` says how) while the rest of pitwall keeps its checks:
//! the training and evaluation that the tests run spend most of their time here.

use std::marker::PhantomData;
use std::mem::MaybeUninit;
use std::sync::OnceLock;

#[cfg(target_arch = "x86_64")]
mod avx2;
mod cols;
mod elu;

#[cfg(test)]
use cols::portable_cols;
pub use cols::{ColsTile, ColsTiles, cols_each, cols_tile};
pub use elu::elu_in_place;

#[cfg(target_arch = "x86_64")]
use avx2::Epilogue;

/// Rows per tile, at most.
pub const MR: usize = 6;

/// Lanes per row, at most.
pub const LANES: usize = 24;

/// One tile of results (a `width`-lane block uses `rows_per_tile(width)` rows of `width`).
pub type Tile = [[f32; LANES]; MR];

/// Rows a tile of `width` lanes has: 3 for 24 lanes (9 accumulators), else 6.
pub fn rows_per_tile(width: usize) -> usize {
    if width == 24 { 3 } else { MR }
}

/// Floats the kernels only write, never read, borrowed exclusively: initialised (the gathered
/// input gradient, zeroed first) or not (the forward pass's output, every element of which the
/// tiles write: zeroing it first was 9 % of the first layer's forward pass).
pub struct WriteOnly<'a> {
    ptr: *mut f32,
    len: usize,
    _borrow: PhantomData<&'a mut [MaybeUninit<f32>]>,
}

impl<'a> From<&'a mut [f32]> for WriteOnly<'a> {
    fn from(values: &'a mut [f32]) -> Self {
        Self { ptr: values.as_mut_ptr(), len: values.len(), _borrow: PhantomData }
    }
}

impl<'a> From<&'a mut [MaybeUninit<f32>]> for WriteOnly<'a> {
    fn from(values: &'a mut [MaybeUninit<f32>]) -> Self {
        Self { ptr: values.as_mut_ptr().cast(), len: values.len(), _borrow: PhantomData }
    }
}

impl WriteOnly<'_> {
    /// `values` written from `at`.
    fn write(&mut self, at: usize, values: &[f32]) {
        assert!(at + values.len() <= self.len, "a row writes past dst");
        // SAFETY: in bounds (checked above) of a buffer borrowed exclusively; writing an f32
        // into MaybeUninit<f32> (same layout) leaves it initialised.
        #[expect(unsafe_code, reason = "writing through the exclusive borrow's pointer")]
        unsafe {
            self.ptr.add(at).copy_from_nonoverlapping(values.as_ptr(), values.len());
        }
    }
}

/// A table of offsets with its largest value, so a kernel call checks its bounds in O(1).
#[derive(Debug, Clone)]
pub struct Offsets {
    values: Vec<u32>,
    max: usize,
}

impl Offsets {
    /// The table, with its largest value found once.
    pub fn new(values: Vec<u32>) -> Self {
        let max = values.iter().copied().max().unwrap_or(0) as usize;
        Self { values, max }
    }

    /// The offsets, in order.
    pub fn as_slice(&self) -> &[u32] {
        &self.values
    }

    /// The largest offset (0 for an empty table).
    pub fn max(&self) -> usize {
        self.max
    }
}

/// Set to `portable` to run the portable kernels on a CPU that has AVX2 (to compare the two, or
/// to rule the SIMD kernels out when something looks wrong).
pub const KERNELS_VAR: &str = "PITWALL_KERNELS";

/// Whether the AVX2 and FMA kernels run: the CPU has both and [`KERNELS_VAR`] does not say
/// `portable`. Found once.
fn simd() -> bool {
    static SIMD: OnceLock<bool> = OnceLock::new();
    *SIMD.get_or_init(|| {
        if std::env::var(KERNELS_VAR).is_ok_and(|v| v.trim() == "portable") {
            return false;
        }
        #[cfg(target_arch = "x86_64")]
        {
            std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}

/// Whether the SIMD kernels run on this CPU (for benchmark reports).
pub fn simd_name() -> &'static str {
    if simd() { "avx2+fma" } else { "portable" }
}

/// See the module docs. `width` is 8, 12, 16 or 24; rows past `rows_per_tile(width)` are
/// unused.
pub fn rows_tile(
    width: usize,
    src: &[f32],
    rows: &[usize; MR],
    taps: &Offsets,
    panel: &[f32],
    init: &[f32; LANES],
    tile: &mut Tile,
) {
    run_rows(width, (src, rows, taps, panel), init, RowsOut::Tile(tile));
}

/// [`rows_tile`] for each of `src_rows`, with row `i`'s result (after ELU when `elu`) written
/// to `dst[dst_rows[i] .. dst_rows[i] + lanes]` straight from the registers: the forward
/// pass's output and the gathered input gradient, with no tile copy and no second pass for the
/// ELU. The rows go through the kernel a tile at a time inside one call, with the bounds
/// checked once for the run: the first layer's reduction is only 75 long, so checking and
/// calling per tile was a tenth of a frame. With AVX2, rows past the last whole tile go
/// through one at a time; the portable loops repeat a short tile's last row and drop it.
///
/// # Panics
/// When the two row lists differ in length or `lanes` exceeds `width`, and, as every entry
/// point here, when a read or a write would leave its slice.
#[expect(clippy::too_many_arguments, reason = "a GEMM's operands")]
pub fn rows_write(
    width: usize,
    src: &[f32],
    src_rows: &[usize],
    taps: &Offsets,
    panel: &[f32],
    init: &[f32; LANES],
    (mut dst, dst_rows): (WriteOnly<'_>, &[usize]),
    (lanes, elu): (usize, bool),
) {
    assert_eq!(src_rows.len(), dst_rows.len(), "one destination per row");
    assert!(lanes <= width, "{lanes} lanes of {width}");
    let Some(&top) = src_rows.iter().max() else { return };
    check_rows(width, src, top, taps, panel);
    assert!(dst_rows.iter().all(|&r| r + lanes <= dst.len), "a row writes past dst");
    #[cfg(target_arch = "x86_64")]
    if simd() {
        let (src, taps, panel, dst) = (src.as_ptr(), taps.as_slice(), panel.as_ptr(), dst.ptr);
        let rows = (src_rows, dst_rows);
        // SAFETY: the features were detected; the asserts above bound every read
        // (src[src_rows[i] + taps[k]], panel[k·width + l] for l < width) and every write
        // (dst[dst_rows[i] + l] for l < lanes, borrowed exclusively for the call).
        #[expect(unsafe_code, reason = "calling a target_feature kernel after detection")]
        unsafe {
            match width {
                8 => avx2::rows_write::<1, 0, 6>(src, rows, taps, panel, init, (dst, lanes, elu)),
                12 => avx2::rows_write::<1, 1, 6>(src, rows, taps, panel, init, (dst, lanes, elu)),
                16 => avx2::rows_write::<2, 0, 6>(src, rows, taps, panel, init, (dst, lanes, elu)),
                _ => avx2::rows_write::<3, 0, 3>(src, rows, taps, panel, init, (dst, lanes, elu)),
            }
        }
        return;
    }
    let r = rows_per_tile(width);
    for (src_tile, dst_tile) in src_rows.chunks(r).zip(dst_rows.chunks(r)) {
        let rows = std::array::from_fn(|i| src_tile[i.min(src_tile.len() - 1)]);
        let mut tile = [[0.0; LANES]; MR];
        portable_tile(width, src, &rows, taps.as_slice(), panel, init, &mut tile);
        for (values, &at) in tile.iter_mut().zip(dst_tile) {
            if elu {
                elu_in_place(&mut values[..lanes]);
            }
            dst.write(at, &values[..lanes]);
        }
    }
}

/// [`rows_tile`] from zero, with row `i` of the result added into `dst[dst_rows[i] ..
/// dst_rows[i] + width]` for the first `valid` rows, one after the other (rows may overlap),
/// straight from the registers: the input gradient's scatter-add.
#[expect(clippy::too_many_arguments, reason = "a GEMM tile's operands")]
pub fn rows_tile_add(
    width: usize,
    src: &[f32],
    rows: &[usize; MR],
    taps: &Offsets,
    panel: &[f32],
    dst: &mut [f32],
    dst_rows: &[usize; MR],
    valid: usize,
) {
    let out = RowsOut::Add { dst, rows: dst_rows, valid };
    run_rows(width, (src, rows, taps, panel), &[0.0; LANES], out);
}

/// Where a rows tile goes: [`rows_tile`] and [`rows_tile_add`].
enum RowsOut<'a> {
    Tile(&'a mut Tile),
    Add { dst: &'a mut [f32], rows: &'a [usize; MR], valid: usize },
}

/// The reads every rows kernel makes: `src[top + taps[k]]` for the largest row start `top`,
/// and `panel[k·width + l]` for `l < width`.
fn check_rows(width: usize, src: &[f32], top: usize, taps: &Offsets, panel: &[f32]) {
    let k = taps.as_slice().len();
    assert!(matches!(width, 8 | 12 | 16 | 24), "tile width {width}");
    assert!(k == 0 || top + taps.max() < src.len(), "a row reads past its input");
    assert!(panel.len() >= k * width, "the weight panel is short");
}

/// The rows kernel's one safe entry: checks every read and every write, then runs the AVX2
/// kernel when this CPU has AVX2 and FMA, the portable loops and the same epilogue otherwise.
fn run_rows(
    width: usize,
    (src, rows, taps, panel): (&[f32], &[usize; MR], &Offsets, &[f32]),
    init: &[f32; LANES],
    out: RowsOut<'_>,
) {
    let top = rows[..rows_per_tile(width)].iter().copied().max().unwrap_or(0);
    check_rows(width, src, top, taps, panel);
    match &out {
        RowsOut::Tile(_) => {}
        RowsOut::Add { dst, rows, valid } => {
            assert!(*valid <= rows_per_tile(width), "{valid} rows in a tile of {width} lanes");
            assert!(rows[..*valid].iter().all(|&r| r + width <= dst.len()), "a row adds past dst");
        }
    }
    #[cfg(target_arch = "x86_64")]
    if simd() {
        let epilogue = match out {
            RowsOut::Tile(tile) => Epilogue::Store(tile),
            RowsOut::Add { dst, rows, valid } => {
                Epilogue::Add { dst: dst.as_mut_ptr(), rows, valid }
            }
        };
        let (src, taps, panel) = (src.as_ptr(), taps.as_slice(), panel.as_ptr());
        // SAFETY: the features were detected; the asserts above bound every read
        // (src[rows[i] + taps[k]], panel[k·width + l] for l < width) and every write (the
        // destinations are borrowed exclusively for the call).
        #[expect(unsafe_code, reason = "calling a target_feature kernel after detection")]
        unsafe {
            match width {
                8 => avx2::rows::<1, 0, 6>(src, rows, taps, panel, init, epilogue),
                12 => avx2::rows::<1, 1, 6>(src, rows, taps, panel, init, epilogue),
                16 => avx2::rows::<2, 0, 6>(src, rows, taps, panel, init, epilogue),
                _ => avx2::rows::<3, 0, 3>(src, rows, taps, panel, init, epilogue),
            }
        }
        return;
    }
    let mut tile = [[0.0; LANES]; MR];
    portable_tile(width, src, rows, taps.as_slice(), panel, init, &mut tile);
    match out {
        RowsOut::Tile(out) => *out = tile,
        RowsOut::Add { dst, rows, valid } => {
            for (values, &at) in tile.iter().zip(rows).take(valid) {
                for (acc, v) in dst[at..at + width].iter_mut().zip(values) {
                    *acc += *v;
                }
            }
        }
    }
}

/// The portable loops for a tile of `width` lanes.
fn portable_tile(
    width: usize,
    src: &[f32],
    rows: &[usize; MR],
    taps: &[u32],
    panel: &[f32],
    init: &[f32; LANES],
    tile: &mut Tile,
) {
    match width {
        8 => portable_rows::<8, 6>(src, rows, taps, panel, init, tile),
        12 => portable_rows::<12, 6>(src, rows, taps, panel, init, tile),
        16 => portable_rows::<16, 6>(src, rows, taps, panel, init, tile),
        _ => portable_rows::<24, 3>(src, rows, taps, panel, init, tile),
    }
}

fn portable_rows<const W: usize, const R: usize>(
    src: &[f32],
    rows: &[usize; MR],
    taps: &[u32],
    panel: &[f32],
    init: &[f32; LANES],
    tile: &mut Tile,
) {
    let mut acc = [[0.0f32; W]; R];
    for row in &mut acc {
        row.copy_from_slice(&init[..W]);
    }
    for (&tap, b) in taps.iter().zip(panel.chunks_exact(W)) {
        for (row, &start) in acc.iter_mut().zip(rows) {
            let a = src[start + tap as usize];
            for (v, &b) in row.iter_mut().zip(b) {
                *v += a * b;
            }
        }
    }
    for (out, row) in tile.iter_mut().zip(&acc) {
        out[..W].copy_from_slice(row);
    }
}

#[cfg(test)]
mod tests;
