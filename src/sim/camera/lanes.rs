//! Four `f32` lanes for the motion pass's resampling: a pixel's three channels (and a spare lane
//! of zeros) in one SSE register on x86-64, where SSE2 is part of the baseline, and a plain
//! array elsewhere.
//!
//! Each operation is the same IEEE operation on each lane as the scalar code it replaces (no
//! fused multiply-add, no reordering), so the bytes a pass makes with it are the scalar pass's
//! exactly. Left to itself, the compiler split the four-lane arithmetic into a lane and a pair.

pub(super) use imp::{Lanes, truncate};

#[cfg(target_arch = "x86_64")]
#[expect(unsafe_code, reason = "SSE intrinsics, which Rust marks unsafe to call")]
mod imp {
    // SAFETY (every `unsafe` block below): the intrinsics need SSE and SSE2, which are part
    // of the x86-64 baseline (every x86-64 CPU has them), and they touch no memory.
    use std::arch::x86_64::{
        __m128, _mm_add_ps, _mm_cvtsi128_si32, _mm_cvttps_epi32, _mm_cvttss_si32, _mm_mul_ps,
        _mm_packs_epi32, _mm_packus_epi16, _mm_set_ps, _mm_set_ss, _mm_set1_ps, _mm_setzero_ps,
        _mm_sub_ps,
    };

    /// Four lanes, laid out as four `f32` (the motion pass's vector rows read them so).
    #[derive(Debug, Clone, Copy)]
    #[repr(transparent)]
    pub struct Lanes(__m128);

    impl Lanes {
        /// `[r, g, b, 0]`.
        #[inline]
        pub fn rgb(r: f32, g: f32, b: f32) -> Self {
            Self(unsafe { _mm_set_ps(0.0, b, g, r) })
        }

        #[inline]
        pub fn zero() -> Self {
            Self(unsafe { _mm_setzero_ps() })
        }

        /// The register itself, for vector code that works on several pixels at once.
        #[inline]
        pub fn vector(self) -> __m128 {
            self.0
        }

        #[inline]
        pub fn splat(v: f32) -> Self {
            Self(unsafe { _mm_set1_ps(v) })
        }

        #[inline]
        pub fn add(self, other: Self) -> Self {
            Self(unsafe { _mm_add_ps(self.0, other.0) })
        }

        #[inline]
        pub fn sub(self, other: Self) -> Self {
            Self(unsafe { _mm_sub_ps(self.0, other.0) })
        }

        #[inline]
        pub fn mul(self, other: Self) -> Self {
            Self(unsafe { _mm_mul_ps(self.0, other.0) })
        }

        /// The first three lanes as bytes, each `lane as u8` (truncated; NaN and negatives give
        /// 0, 256 and up 255).
        #[inline]
        pub fn bytes(self) -> [u8; 3] {
            // Truncation to i32 (NaN and overflow give i32::MIN), then two saturating packs:
            // to i16 (i32::MIN becomes -32768) and to u8 (negatives become 0, 256 and up 255).
            let packed = unsafe {
                let ints = _mm_cvttps_epi32(self.0);
                let words = _mm_packs_epi32(ints, ints);
                _mm_cvtsi128_si32(_mm_packus_epi16(words, words))
            };
            let [r, g, b, _] = packed.to_le_bytes();
            [r, g, b]
        }
    }

    /// `v as usize` for `v` in `0.0..2^31`: one truncating conversion, without the range
    /// checks of a saturating `as`. Anything else (NaN, negatives) gives some other value,
    /// which the callers clamp to an index.
    #[inline]
    pub fn truncate(v: f32) -> usize {
        unsafe { _mm_cvttss_si32(_mm_set_ss(v)) as u32 as usize }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod imp {
    /// Four lanes.
    #[derive(Debug, Clone, Copy)]
    pub struct Lanes([f32; 4]);

    impl Lanes {
        /// `[r, g, b, 0]`.
        #[inline]
        pub fn rgb(r: f32, g: f32, b: f32) -> Self {
            Self([r, g, b, 0.0])
        }

        #[inline]
        pub fn zero() -> Self {
            Self([0.0; 4])
        }

        #[inline]
        pub fn splat(v: f32) -> Self {
            Self([v; 4])
        }

        #[inline]
        pub fn add(self, other: Self) -> Self {
            Self(std::array::from_fn(|k| self.0[k] + other.0[k]))
        }

        #[inline]
        pub fn sub(self, other: Self) -> Self {
            Self(std::array::from_fn(|k| self.0[k] - other.0[k]))
        }

        #[inline]
        pub fn mul(self, other: Self) -> Self {
            Self(std::array::from_fn(|k| self.0[k] * other.0[k]))
        }

        /// The first three lanes as bytes, each `lane as u8`.
        #[inline]
        pub fn bytes(self) -> [u8; 3] {
            std::array::from_fn(|k| self.0[k] as u8)
        }
    }

    /// `v as usize`.
    #[inline]
    pub fn truncate(v: f32) -> usize {
        v as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_round_as_the_scalar_casts_do() {
        for v in [
            0.0f32,
            0.49,
            0.5,
            1.0,
            127.9,
            254.99,
            255.0,
            255.5,
            255.9,
            256.0,
            300.0,
            -0.5,
            -3.0,
            f32::NAN,
        ] {
            assert_eq!(Lanes::splat(v).bytes(), [v as u8; 3], "{v}");
        }
        let sum =
            Lanes::rgb(1.5, 2.25, 200.0).add(Lanes::rgb(0.25, 0.5, 0.75)).sub(Lanes::splat(0.5));
        assert_eq!(sum.mul(Lanes::splat(2.0)).bytes(), [2, 4, 255]);
        for v in [0.0f32, 0.999, 1.0, 7.5, 319.99, 320.0] {
            assert_eq!(truncate(v), v as usize, "{v}");
        }
    }
}
