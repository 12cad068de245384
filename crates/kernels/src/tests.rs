//! The kernels against the portable loops and the formulas they implement.

use super::*;

/// The ELU the SIMD forward pass applies in registers, against f64 `expm1` over [-87, 0]:
/// within 4e-7 (its `exp` is within 3e-7 relative, then the `- 1` rounds to f32), and exact
/// -1 and identity where they must be.
#[cfg(target_arch = "x86_64")]
#[test]
fn the_registers_elu_matches_libm() {
    if !simd() {
        use std::io::Write as _;
        // Past the harness's capture, so `cargo test` shows the skip; CI's machines have AVX2.
        let why = "this CPU has no AVX2 and FMA: the registers' ELU is not used here";
        assert!(std::env::var("CI").as_deref() != Ok("true"), "{why} (under CI=true this fails)");
        let _ = writeln!(std::io::stderr(), "SKIPPED: {why}");
        return;
    }
    let mut worst: f64 = 0.0;
    for chunk in (0..=870_000).collect::<Vec<i32>>().chunks(8) {
        let mut z = [0.0f32; 8];
        for (z, &i) in z.iter_mut().zip(chunk) {
            *z = -(i as f32) * 1e-4;
        }
        // SAFETY: the CPU has AVX2 and FMA (checked above).
        #[expect(unsafe_code, reason = "calling a target_feature function after detection")]
        let e = unsafe { avx2::elu_lanes(z) };
        for (z, e) in z.iter().zip(e) {
            worst = worst.max((f64::from(e) - f64::from(*z).exp_m1()).abs());
        }
    }
    assert!(worst < 4e-7, "worst error {worst:e}");
    // SAFETY: as above.
    #[expect(unsafe_code, reason = "calling a target_feature function after detection")]
    let e = unsafe { avx2::elu_lanes([-100.0, -87.5, 0.0, 2.5, -0.5, 1e-8, -1e-8, 40.0]) };
    assert_eq!(e[..4], [-1.0, -1.0, 0.0, 2.5]);
    assert!((e[4] - (-0.5f32).exp_m1()).abs() < 1e-7, "{e:?}");
    assert_eq!(e[5], 1e-8);
    assert_eq!(e[7], 40.0);
}

/// The SIMD kernels (when this CPU has them) against the portable ones, which are plain
/// loops over the formulas in the module docs, for every tile shape.
#[test]
fn simd_and_portable_kernels_agree() {
    let src: Vec<f32> = (0..500).map(|i| ((i * 37 % 101) as f32 - 50.0) / 50.0).collect();
    let taps = Offsets::new(vec![0, 1, 2, 7, 40, 41, 99]);
    let panel: Vec<f32> = (0..7 * 24).map(|i| ((i * 13 % 29) as f32 - 14.0) / 14.0).collect();
    let rows = [0, 3, 10, 200, 201, 390];
    let init: [f32; LANES] = std::array::from_fn(|l| l as f32 * 0.1);
    let bases = Offsets::new(vec![0, 5, 17, 300]);
    let offs = [0, 1, 2, 3, 50, 99];
    for width in [8, 12, 16, 24] {
        let (mut fast, mut plain) = ([[0.0; LANES]; MR], [[0.0; LANES]; MR]);
        rows_tile(width, &src, &rows, &taps, &panel, &init, &mut fast);
        let t = taps.as_slice();
        portable_tile(width, &src, &rows, t, &panel, &init, &mut plain);
        assert_close(&fast, &plain, width);
        // One element by the formula.
        let want = init[2]
            + t.iter()
                .enumerate()
                .map(|(k, &tap)| src[rows[2] + tap as usize] * panel[k * width + 2])
                .sum::<f32>();
        assert!((fast[2][2] - want).abs() < 1e-5, "{} against {want}", fast[2][2]);

        let (mut fast, mut plain) = ([[1.0; LANES]; MR], [[1.0; LANES]; MR]);
        cols_tile(width, &src, &bases, &offs, (&panel, 30), &mut fast);
        let b = bases.as_slice();
        match width {
            8 => portable_cols::<8, 6>(&src, b, &offs, &panel, 30, &mut plain),
            12 => portable_cols::<12, 6>(&src, b, &offs, &panel, 30, &mut plain),
            16 => portable_cols::<16, 6>(&src, b, &offs, &panel, 30, &mut plain),
            _ => portable_cols::<24, 3>(&src, b, &offs, &panel, 30, &mut plain),
        }
        assert_close(&fast, &plain, width);
        let want = 1.0
            + b.iter()
                .enumerate()
                .map(|(j, &base)| src[base as usize + offs[1]] * panel[j * 30 + 5])
                .sum::<f32>();
        assert!((fast[1][5] - want).abs() < 1e-5, "{} against {want}", fast[1][5]);
    }
}

/// A rows tile's operands: 300 source values, taps `0..taps` and a 24-lane panel (values
/// spread over ±11/`src_div` and ±8/`panel_div`), and six rows five apart.
fn rows_operands(
    taps: u32,
    src_div: f32,
    panel_div: f32,
) -> (Vec<f32>, Offsets, Vec<f32>, [usize; MR]) {
    let src = (0..300).map(|i| ((i * 7 % 23) as f32 - 11.0) / src_div).collect();
    let panel = (0..taps * 24).map(|i| ((i * 5 % 17) as f32 - 8.0) / panel_div).collect();
    (src, Offsets::new((0..taps).collect()), panel, [0, 5, 10, 15, 20, 25])
}

/// The fused scatter-add against the tile plus a plain add, with rows that overlap (each
/// row must see the previous row's sum).
#[test]
fn adding_a_tile_into_overlapping_rows_matches_adding_it_row_by_row() {
    let (src, taps, panel, rows) = rows_operands(5, 11.0, 8.0);
    for width in [8, 12, 16, 24] {
        let valid = rows_per_tile(width) - 1;
        let dst_rows = [0, 4, 8, 12, 16, 20];
        let mut want: Vec<f32> = (0..64).map(|i| i as f32).collect();
        let mut got = want.clone();
        let mut tile = [[0.0; LANES]; MR];
        rows_tile(width, &src, &rows, &taps, &panel, &[0.0; LANES], &mut tile);
        for (values, &at) in tile.iter().zip(&dst_rows).take(valid) {
            for (acc, v) in want[at..at + width].iter_mut().zip(values) {
                *acc += *v;
            }
        }
        rows_tile_add(width, &src, &rows, &taps, &panel, &mut got, &dst_rows, valid);
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-5, "width {width}: {got:?} against {want:?}");
        }
    }
}

/// The write epilogue (ELU in registers, partial lane counts) over runs of several tiles with
/// a short last one, against one row per tile, the scalar ELU and a copy.
#[test]
fn writing_a_run_of_rows_with_elu_matches_the_tile_and_the_scalar_elu() {
    let src: Vec<f32> = (0..400).map(|i| ((i * 29 % 83) as f32 - 41.0) / 41.0).collect();
    let taps = Offsets::new((0..9).map(|t| t * 7).collect());
    let panel: Vec<f32> = (0..9 * 24).map(|i| ((i * 13 % 31) as f32 - 15.0) / 15.0).collect();
    let init: [f32; LANES] = std::array::from_fn(|l| l as f32 * 0.3 - 3.0);
    let cases = [(8, 4), (12, 12), (12, 10), (16, 16), (16, 12), (24, 24), (24, 20)];
    for ((width, lanes), count) in cases.into_iter().flat_map(|c| [(c, 1), (c, 6), (c, 14)]) {
        // Rows out of order and destinations that are not a stride apart.
        let src_rows: Vec<usize> = (0..count).map(|i| (i * 37) % 300).collect();
        let dst_rows: Vec<usize> = (0..count).map(|i| (count - 1 - i) * 30 + i % 3).collect();
        let mut got = vec![7.0f32; 30 * count + 30];
        let dst = ((&mut got[..]).into(), &dst_rows[..]);
        rows_write(width, &src, &src_rows, &taps, &panel, &init, dst, (lanes, true));
        let mut want = vec![7.0f32; 30 * count + 30];
        for (&row, &at) in src_rows.iter().zip(&dst_rows) {
            let mut tile = [[0.0; LANES]; MR];
            rows_tile(width, &src, &[row; MR], &taps, &panel, &init, &mut tile);
            elu_in_place(&mut tile[0][..lanes]);
            want[at..at + lanes].copy_from_slice(&tile[0][..lanes]);
        }
        assert!(want.iter().any(|v| *v < 0.0 && *v > -1.0), "some ELU values are curved");
        for (g, w) in got.iter().zip(&want) {
            let case = format!("{width}/{lanes}, {count} rows");
            assert!((g - w).abs() <= 1e-6 * w.abs().max(1.0), "{case}: {g} against {w}");
        }
    }
}

#[test]
#[should_panic(expected = "writes past dst")]
fn a_run_writing_past_its_destination_is_refused() {
    let src = [0.0f32; 10];
    let taps = Offsets::new(vec![0, 1]);
    let mut dst = [0.0f32; 20];
    let rows = ((&mut dst[..]).into(), &[0, 8, 13][..]);
    rows_write(8, &src, &[0, 1, 2], &taps, &[0.0; 16], &[0.0; LANES], rows, (8, false));
}

fn assert_close(a: &Tile, b: &Tile, width: usize) {
    for (ra, rb) in a.iter().zip(b).take(rows_per_tile(width)) {
        for (x, y) in ra[..width].iter().zip(&rb[..width]) {
            assert!((x - y).abs() < 1e-5, "{x} against {y}");
        }
    }
}

#[test]
#[should_panic(expected = "past its input")]
fn a_row_past_the_input_is_refused() {
    let src = [0.0f32; 10];
    let taps = Offsets::new(vec![0, 5]);
    let mut tile = [[0.0; LANES]; MR];
    rows_tile(8, &src, &[0, 0, 0, 0, 0, 5], &taps, &[0.0; 16], &[0.0; LANES], &mut tile);
}
