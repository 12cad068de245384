//! The weight gradient's kernel entries: [`cols_tile`] (see the parent module), the same into
//! running sums in place, and over a list of tiles checked once.

#[cfg(target_arch = "x86_64")]
use super::avx2;
use super::{LANES, MR, Offsets, Tile, rows_per_tile, simd};

/// See the module docs. `width` is 8, 12, 16 or 24 (rows as in [`rows_tile`]); `tile` is
/// accumulated into.
pub(in crate::model::conv) fn cols_tile(
    width: usize,
    src: &[f32],
    bases: &Offsets,
    offs: &[usize; MR],
    g: (&[f32], usize),
    tile: &mut Tile,
) {
    let tile_rows = std::array::from_fn(|i| i * LANES);
    cols_rows(width, src, bases, offs, g, (tile.as_flattened_mut(), &tile_rows));
}

/// [`cols_tile`] accumulating into `sum[sum_rows[i] .. sum_rows[i] + width]` (rows that do not
/// overlap) in place of a tile: the weight gradient's running sums, with no copy into a tile and
/// back around each call.
fn cols_rows(
    width: usize,
    src: &[f32],
    bases: &Offsets,
    offs: &[usize; MR],
    (g, g_stride): (&[f32], usize),
    (sum, sum_rows): (&mut [f32], &[usize; MR]),
) {
    let (j, r) = (bases.as_slice().len(), rows_per_tile(width));
    let top = offs[..r].iter().copied().max().unwrap_or(0);
    assert!(matches!(width, 8 | 12 | 16 | 24), "tile width {width}");
    assert!(j == 0 || bases.max() + top < src.len(), "a patch element is past the input");
    assert!(j == 0 || (j - 1) * g_stride + width <= g.len(), "the gradient block is short");
    assert!(sum_rows[..r].iter().all(|&at| at + width <= sum.len()), "a row is past the sums");
    #[cfg(target_arch = "x86_64")]
    if simd() {
        // SAFETY: as in `rows_tile`: features detected, every index bounded by the asserts,
        // `sum` borrowed exclusively.
        #[expect(unsafe_code, reason = "calling a target_feature kernel after detection")]
        unsafe {
            let (src, bases, g) = (src.as_ptr(), bases.as_slice(), (g.as_ptr(), g_stride));
            let out = (sum.as_mut_ptr(), sum_rows);
            match width {
                8 => avx2::cols::<1, 0, 6>(src, bases, offs, g, out),
                12 => avx2::cols::<1, 1, 6>(src, bases, offs, g, out),
                16 => avx2::cols::<2, 0, 6>(src, bases, offs, g, out),
                _ => avx2::cols::<3, 0, 3>(src, bases, offs, g, out),
            }
        }
        return;
    }
    let mut tile = [[0.0; LANES]; MR];
    for (values, &at) in tile.iter_mut().zip(sum_rows).take(r) {
        values[..width].copy_from_slice(&sum[at..at + width]);
    }
    let b = bases.as_slice();
    match width {
        8 => portable_cols::<8, 6>(src, b, offs, g, g_stride, &mut tile),
        12 => portable_cols::<12, 6>(src, b, offs, g, g_stride, &mut tile),
        16 => portable_cols::<16, 6>(src, b, offs, g, g_stride, &mut tile),
        _ => portable_cols::<24, 3>(src, b, offs, g, g_stride, &mut tile),
    }
    for (values, &at) in tile.iter().zip(sum_rows).take(r) {
        sum[at..at + width].copy_from_slice(&values[..width]);
    }
}

/// One tile of the weight gradient's running sums: the patch offsets its rows read and where
/// its rows' sums lie (`width` lanes each, rows that do not overlap).
#[derive(Debug, Clone, Copy)]
pub(in crate::model::conv) struct ColsTile {
    pub offs: [usize; MR],
    pub rows: [usize; MR],
}

/// Tiles of one width, checked once, that [`cols_each`] runs over block after block.
#[derive(Debug, Clone)]
pub(in crate::model::conv) struct ColsTiles {
    width: usize,
    tiles: Vec<ColsTile>,
    /// The largest offset and the end of the furthest row any tile names.
    top: usize,
    end: usize,
}

impl ColsTiles {
    /// `tiles` of `width` lanes (8, 12, 16 or 24; `rows_per_tile(width)` rows each).
    pub fn new(width: usize, tiles: Vec<ColsTile>) -> Self {
        assert!(matches!(width, 8 | 12 | 16 | 24), "tile width {width}");
        let r = rows_per_tile(width);
        let top = tiles.iter().flat_map(|t| &t.offs[..r]).copied().max().unwrap_or(0);
        let end = tiles.iter().flat_map(|t| &t.rows[..r]).map(|&at| at + width).max().unwrap_or(0);
        Self { width, tiles, top, end }
    }
}

/// [`cols_rows`] for every tile of `tiles` in turn over the same positions and gradient rows,
/// with the bounds checked once for them all.
pub(in crate::model::conv) fn cols_each(
    src: &[f32],
    bases: &Offsets,
    tiles: &ColsTiles,
    (g, g_stride): (&[f32], usize),
    sum: &mut [f32],
) {
    let (j, width) = (bases.as_slice().len(), tiles.width);
    if j == 0 || tiles.tiles.is_empty() {
        return;
    }
    assert!(bases.max() + tiles.top < src.len(), "a patch element is past the input");
    assert!((j - 1) * g_stride + width <= g.len(), "the gradient block is short");
    assert!(tiles.end <= sum.len(), "a row is past the sums");
    #[cfg(target_arch = "x86_64")]
    if simd() {
        // SAFETY: as in `cols_rows`, for every tile: features detected, every index bounded
        // by the asserts above (each tile's offsets and rows lie within the maxima checked),
        // `sum` borrowed exclusively.
        #[expect(unsafe_code, reason = "calling a target_feature kernel after detection")]
        unsafe {
            let (src, bases, g) = (src.as_ptr(), bases.as_slice(), (g.as_ptr(), g_stride));
            let (t, sum) = (tiles.tiles.as_slice(), sum.as_mut_ptr());
            match width {
                8 => avx2::cols_each::<1, 0, 6>(src, bases, t, g, sum),
                12 => avx2::cols_each::<1, 1, 6>(src, bases, t, g, sum),
                16 => avx2::cols_each::<2, 0, 6>(src, bases, t, g, sum),
                _ => avx2::cols_each::<3, 0, 3>(src, bases, t, g, sum),
            }
        }
        return;
    }
    for tile in &tiles.tiles {
        cols_rows(width, src, bases, &tile.offs, (g, g_stride), (&mut *sum, &tile.rows));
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
