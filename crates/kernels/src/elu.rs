//! The ELU (alpha 1) the portable kernels apply after a tile, with its `exp` for negative
//! arguments: branch-free, so that the compiler vectorises it.

/// `v = elu(v)` (alpha 1), branch-free so that it vectorises: libm's `expm1f`, one call per
/// negative value, cost a third of the GEMM's time in a single-frame forward pass. With AVX2
/// and FMA the kernels apply the same function in registers (the same steps with fused
/// multiply-adds); this one serves the portable kernels.
pub fn elu_in_place(values: &mut [f32]) {
    for v in values {
        let z = *v;
        let e = exp_neg(z.min(0.0)) - 1.0;
        *v = if z < 0.0 { e } else { z };
    }
}

/// `exp(z)` for `z <= 0`, relative error below 3e-7: `z = i·ln 2 + r` with `i` an integer
/// (Cody and Waite's two-part ln 2, so `r` keeps its precision for large `|z|`) and `|r| <=
/// ln(2)/2`, `exp(r)` from its degree-6 Taylor polynomial (remainder at most `0.347^7 / 7!` =
/// 1.2e-7), and `2^i` built in the exponent bits. Below -87 it returns 0 (ELU's `exp(z) - 1` is
/// then -1 to f32 precision).
#[inline]
fn exp_neg(z: f32) -> f32 {
    // ln 2 = LN2_HI + LN2_LO; LN2_HI has 16 significant bits, so i * LN2_HI is exact.
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // Rounding by adding 1.5·2^23 leaves i in the low mantissa bits: no `round` (a libm call
    // without SSE4.1) and no float-to-int conversion, so the loop stays in vector registers.
    const SHIFT: f32 = 12_582_912.0;
    let shifted = z.max(-87.0) * std::f32::consts::LOG2_E + SHIFT;
    let i = shifted - SHIFT;
    let r = (z - i * LN2_HI) - i * LN2_LO;
    let mut p = 1.0 / 720.0;
    for c in [1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 1.0 / 2.0, 1.0, 1.0] {
        p = p * r + c;
    }
    // i is in [-126, 0]: 2^i is the float with exponent bits i + 127.
    let i_bits = shifted.to_bits().wrapping_sub(SHIFT.to_bits());
    let scale = f32::from_bits(i_bits.wrapping_add(127) << 23);
    if z < -87.0 { 0.0 } else { p * scale }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fast_exp_matches_libm_to_its_documented_error_over_the_elu_range() {
        let mut worst: f64 = 0.0;
        for i in 0..=870_000 {
            let z = -(i as f32) * 1e-4;
            let exact = f64::from(z).exp();
            worst = worst.max(((f64::from(exp_neg(z)) - exact) / exact).abs());
        }
        assert!(worst < 3e-7, "worst relative error {worst:e}");
        assert_eq!(exp_neg(-100.0), 0.0);
        assert_eq!(exp_neg(0.0), 1.0);
        let mut row = [-0.75f32, 0.75, -19.75, 0.25];
        elu_in_place(&mut row);
        let want = [(-0.75f32).exp_m1(), 0.75, (-19.75f32).exp_m1(), 0.25];
        for (got, want) in row.iter().zip(want) {
            assert!((got - want).abs() < 1e-6, "{row:?}");
        }
    }
}
