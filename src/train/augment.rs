//! Training-time augmentation, as the method's reference code does it: random horizontal and vertical translation with a
//! steering correction per pixel of horizontal shift (0.002, as the reference code), random
//! horizontal flip that negates steering and leaves throttle, and brightness. Seeded, and each
//! part switchable. Works on the 160 x 80 network input, so it costs microseconds a sample.

use crate::model::pilotnet::{INPUT_HEIGHT, INPUT_WIDTH};
use crate::model::preprocess::Input;
use crate::sim::rng::SplitMix64;

/// What to do to each training sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Augment {
    /// Largest horizontal shift, input pixels either way (0: off).
    pub shift_x_px: f64,
    /// Largest vertical shift, input pixels either way (0: off).
    pub shift_y_px: f64,
    /// Steering added per pixel the image content moves right (the car is then further left of
    /// where it should be, so it must steer right).
    pub steering_per_px: f64,
    /// Mirror half the samples, negating steering.
    pub flip: bool,
    /// Brightness scaled by a factor in 1 +- this (0: off).
    pub brightness: f64,
}

impl Default for Augment {
    fn default() -> Self {
        Self {
            shift_x_px: 20.0,
            shift_y_px: 5.0,
            steering_per_px: 0.002,
            flip: true,
            brightness: 0.3,
        }
    }
}

impl Augment {
    /// No augmentation.
    pub const OFF: Self = Self {
        shift_x_px: 0.0,
        shift_y_px: 0.0,
        steering_per_px: 0.002,
        flip: false,
        brightness: 0.0,
    };

    /// An augmented copy of `input` and its steering; throttle is never changed.
    pub fn apply(&self, input: &Input, steering: f32, rng: &mut SplitMix64) -> (Input, f32) {
        let dx = if self.shift_x_px > 0.0 {
            rng.range(-self.shift_x_px, self.shift_x_px).round()
        } else {
            0.0
        };
        let dy = if self.shift_y_px > 0.0 {
            rng.range(-self.shift_y_px, self.shift_y_px).round()
        } else {
            0.0
        };
        let flip = self.flip && rng.next_f64() < 0.5;
        let gain = if self.brightness > 0.0 {
            rng.range(1.0 - self.brightness, 1.0 + self.brightness)
        } else {
            1.0
        };
        let mut steering = f64::from(steering) + dx * self.steering_per_px;
        if flip {
            steering = -steering;
        }
        let (w, h) = (INPUT_WIDTH as i64, INPUT_HEIGHT as i64);
        let (dx, dy) = (dx as i64, dy as i64);
        // The brightness of each of the 256 values, worked out once: the same numbers as per
        // pixel, without a multiply and a libm `round` for every one of a sample's 38,400.
        let scaled: [u8; 256] = std::array::from_fn(|v| (v as f64 * gain).round().min(255.0) as u8);
        let mut out = vec![0u8; input.0.len()];
        for y in 0..h {
            let sy = y - dy;
            if !(0..h).contains(&sy) {
                continue;
            }
            for x in 0..w {
                // Shift first, then mirror: the correction belongs to the unmirrored shift.
                let ox = if flip { w - 1 - x } else { x };
                let sx = x - dx;
                if !(0..w).contains(&sx) {
                    continue;
                }
                let src = ((sy * w + sx) * 3) as usize;
                let dst = ((y * w + ox) * 3) as usize;
                for c in 0..3 {
                    out[dst + c] = scaled[usize::from(input.0[src + c])];
                }
            }
        }
        (Input(out), steering.clamp(-1.0, 1.0) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::preprocess::INPUT_BYTES;

    fn marked() -> Input {
        let mut bytes = vec![0u8; INPUT_BYTES];
        // A bright pixel at column 10, row 40.
        bytes[(40 * INPUT_WIDTH + 10) * 3..][..3].copy_from_slice(&[200, 100, 50]);
        Input(bytes)
    }

    fn find(input: &Input) -> (usize, usize) {
        let p = input.0.chunks_exact(3).position(|px| px[0] > 0).unwrap();
        (p % INPUT_WIDTH, p / INPUT_WIDTH)
    }

    #[test]
    fn a_flip_mirrors_and_negates_steering_only() {
        let only_flip = Augment { flip: true, ..Augment::OFF };
        let mut flipped = 0;
        let mut rng = SplitMix64::new(3);
        for _ in 0..20 {
            let (out, s) = only_flip.apply(&marked(), 0.3, &mut rng);
            if find(&out) == (INPUT_WIDTH - 1 - 10, 40) {
                flipped += 1;
                assert_eq!(s, -0.3);
            } else {
                assert_eq!((find(&out), s), ((10, 40), 0.3));
            }
        }
        assert!((5..=15).contains(&flipped), "about half are flipped: {flipped}");
    }

    #[test]
    fn a_shift_moves_the_image_and_corrects_steering_per_pixel() {
        let shift = Augment { shift_x_px: 8.0, shift_y_px: 3.0, ..Augment::OFF };
        let mut rng = SplitMix64::new(9);
        for _ in 0..20 {
            let (out, s) = shift.apply(&marked(), 0.1, &mut rng);
            let (x, y) = find(&out);
            let dx = x as f64 - 10.0;
            assert!(dx.abs() <= 8.0 && (y as i64 - 40).abs() <= 3);
            assert!((f64::from(s) - (0.1 + dx * 0.002)).abs() < 1e-6, "{s} for a shift of {dx}");
        }
    }

    #[test]
    fn brightness_scales_every_value_and_rounds_it_as_the_formula_says() {
        let only_brightness = Augment { brightness: 0.3, ..Augment::OFF };
        let every_value: Vec<u8> = (0..INPUT_BYTES).map(|i| (i % 256) as u8).collect();
        for seed in 0..20 {
            // With only brightness on, the gain is the one number drawn.
            let gain = SplitMix64::new(seed).range(0.7, 1.3);
            let (out, _) =
                only_brightness.apply(&Input(every_value.clone()), 0.0, &mut SplitMix64::new(seed));
            for (v, got) in every_value.iter().zip(&out.0) {
                let want = (f64::from(*v) * gain).round().min(255.0) as u8;
                assert_eq!(*got, want, "value {v} at gain {gain}");
            }
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_augmentation() {
        let a = Augment::default().apply(&marked(), 0.0, &mut SplitMix64::new(5));
        let b = Augment::default().apply(&marked(), 0.0, &mut SplitMix64::new(5));
        assert_eq!(a, b);
    }
}
