//! The weight gradient's kernel entries: [`cols_tile`] (see the crate docs), and
//! [`cols_each`], the same into running sums in place over a list of tiles checked once.

#[cfg(target_arch = "x86_64")]
use super::avx2;
use super::{LANES, MR, Offsets, Tile, rows_per_tile, simd};

/// See the module docs. `width` is 8, 12, 16 or 24 (rows as in [`rows_tile`]); `tile` is
/// accumulated into.
pub fn cols_tile(
    width: usize,
    src: &[f32],
    bases: &Offsets,
    offs: &[usize; MR],
    g: (&[f32], usize),
    tile: &mut Tile,
) {
    let one = ColsTile { offs: *offs, rows: std::array::from_fn(|i| i * LANES) };
    let (top, end) = reach(width, std::slice::from_ref(&one));
    run_cols(width, src, bases, (std::slice::from_ref(&one), top, end), g, tile.as_flattened_mut());
}

/// One tile of the weight gradient's running sums: the patch offsets its rows read and where
/// its rows' sums lie (`width` lanes each, rows that do not overlap).
#[derive(Debug, Clone, Copy)]
pub struct ColsTile {
    /// Where each row's patch element lies from a position's base in `src`.
    pub offs: [usize; MR],
    /// Where each row's running sums start.
    pub rows: [usize; MR],
}

/// Tiles of one width, checked once, that [`cols_each`] runs over block after block.
#[derive(Debug, Clone)]
pub struct ColsTiles {
    width: usize,
    tiles: Vec<ColsTile>,
    /// See [`reach`].
    top: usize,
    end: usize,
}

impl ColsTiles {
    /// `tiles` of `width` lanes (8, 12, 16 or 24; `rows_per_tile(width)` rows each).
    ///
    /// # Panics
    /// On any other width.
    pub fn new(width: usize, tiles: Vec<ColsTile>) -> Self {
        assert!(matches!(width, 8 | 12 | 16 | 24), "tile width {width}");
        let (top, end) = reach(width, &tiles);
        Self { width, tiles, top, end }
    }
}

/// The largest offset any of `tiles` reads and the end of the furthest row of sums it names.
fn reach(width: usize, tiles: &[ColsTile]) -> (usize, usize) {
    let r = rows_per_tile(width);
    let top = tiles.iter().flat_map(|t| &t.offs[..r]).copied().max().unwrap_or(0);
    let end = tiles.iter().flat_map(|t| &t.rows[..r]).map(|&at| at + width).max().unwrap_or(0);
    (top, end)
}

/// `sum[rows[i] .. rows[i] + width] += Σ_j src[bases[j] + offs[i]] · g[j·g_stride ..]` for
/// every tile of `tiles` in turn over the same positions and gradient rows, with the bounds
/// checked once for them all: a block's tiles in one call.
pub fn cols_each(
    src: &[f32],
    bases: &Offsets,
    tiles: &ColsTiles,
    g: (&[f32], usize),
    sum: &mut [f32],
) {
    run_cols(tiles.width, src, bases, (&tiles.tiles, tiles.top, tiles.end), g, sum);
}

/// The weight-gradient kernel's one safe entry: checks every read and write against the
/// tiles' reach (`top`, `end`, from [`reach`]), then runs the AVX2 kernel when this CPU has
/// AVX2 and FMA, the portable loops otherwise.
fn run_cols(
    width: usize,
    src: &[f32],
    bases: &Offsets,
    (tiles, top, end): (&[ColsTile], usize, usize),
    (g, g_stride): (&[f32], usize),
    sum: &mut [f32],
) {
    let j = bases.as_slice().len();
    assert!(matches!(width, 8 | 12 | 16 | 24), "tile width {width}");
    if j == 0 || tiles.is_empty() {
        return;
    }
    assert!(bases.max() + top < src.len(), "a patch element is past the input");
    assert!((j - 1) * g_stride + width <= g.len(), "the gradient block is short");
    assert!(end <= sum.len(), "a row is past the sums");
    #[cfg(target_arch = "x86_64")]
    if simd() {
        // SAFETY: the features were detected; every index is bounded by the asserts above
        // (each tile's offsets and rows lie within the reach checked), and `sum` is borrowed
        // exclusively.
        #[expect(unsafe_code, reason = "calling a target_feature kernel after detection")]
        unsafe {
            let (src, bases, g) = (src.as_ptr(), bases.as_slice(), (g.as_ptr(), g_stride));
            let sum = sum.as_mut_ptr();
            match width {
                8 => avx2::cols_each::<1, 0, 6>(src, bases, tiles, g, sum),
                12 => avx2::cols_each::<1, 1, 6>(src, bases, tiles, g, sum),
                16 => avx2::cols_each::<2, 0, 6>(src, bases, tiles, g, sum),
                _ => avx2::cols_each::<3, 0, 3>(src, bases, tiles, g, sum),
            }
        }
        return;
    }
    let (r, b) = (rows_per_tile(width), bases.as_slice());
    for t in tiles {
        let mut tile = [[0.0; LANES]; MR];
        for (values, &at) in tile.iter_mut().zip(&t.rows).take(r) {
            values[..width].copy_from_slice(&sum[at..at + width]);
        }
        match width {
            8 => portable_cols::<8, 6>(src, b, &t.offs, g, g_stride, &mut tile),
            12 => portable_cols::<12, 6>(src, b, &t.offs, g, g_stride, &mut tile),
            16 => portable_cols::<16, 6>(src, b, &t.offs, g, g_stride, &mut tile),
            _ => portable_cols::<24, 3>(src, b, &t.offs, g, g_stride, &mut tile),
        }
        for (values, &at) in tile.iter().zip(&t.rows).take(r) {
            sum[at..at + width].copy_from_slice(&values[..width]);
        }
    }
}

pub(super) fn portable_cols<const W: usize, const R: usize>(
    src: &[f32],
    bases: &[u32],
    offs: &[usize; MR],
    g: &[f32],
    g_stride: usize,
    tile: &mut Tile,
) {
    let mut acc = [[0.0f32; W]; R];
    for (row, out) in acc.iter_mut().zip(tile.iter()) {
        row.copy_from_slice(&out[..W]);
    }
    for (j, &base) in bases.iter().enumerate() {
        let b = &g[j * g_stride..j * g_stride + W];
        for (row, &off) in acc.iter_mut().zip(offs) {
            let a = src[base as usize + off];
            for (v, &b) in row.iter_mut().zip(b) {
                *v += a * b;
            }
        }
    }
    for (out, row) in tile.iter_mut().zip(&acc) {
        out[..W].copy_from_slice(row);
    }
}
