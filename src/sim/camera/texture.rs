//! Procedural, mipmapped noise textures for asphalt and grass.
//!
//! The renderer picks the mip level from each pixel's ground footprint, so distant ground is
//! drawn from pre-averaged texels: the far field is smooth and does not shimmer as the car moves.

use crate::sim::rng::SplitMix64;

const SIZE_LOG2: u32 = 8;
const SIZE: usize = 1 << SIZE_LOG2;

/// A tileable greyscale texture with its mip chain; values average to zero.
#[derive(Debug, Clone)]
pub struct NoiseTexture {
    levels: Vec<Vec<f32>>,
    /// World size of one level-0 texel.
    texel_m: f32,
}

impl NoiseTexture {
    /// Builds a texture of `octaves` of value noise from `seed`, `texel_m` metres per texel.
    pub fn new(seed: u64, texel_m: f32, octaves: u32) -> Self {
        let mut rng = SplitMix64::new(seed);
        let mut base = vec![0f32; SIZE * SIZE];
        let mut amplitude = 1.0;
        for octave in 0..octaves {
            let cells = 4usize << octave;
            let lattice: Vec<f32> =
                (0..cells * cells).map(|_| rng.next_f64() as f32 * 2.0 - 1.0).collect();
            let scale = cells as f32 / SIZE as f32;
            for y in 0..SIZE {
                for x in 0..SIZE {
                    let fx = x as f32 * scale;
                    let fy = y as f32 * scale;
                    let (ix, iy) = (fx as usize, fy as usize);
                    let (tx, ty) = (smooth(fx - ix as f32), smooth(fy - iy as f32));
                    let at = |i: usize, j: usize| lattice[(j % cells) * cells + (i % cells)];
                    let v = (at(ix, iy) * (1.0 - tx) + at(ix + 1, iy) * tx) * (1.0 - ty)
                        + (at(ix, iy + 1) * (1.0 - tx) + at(ix + 1, iy + 1) * tx) * ty;
                    base[y * SIZE + x] += v * amplitude;
                }
            }
            amplitude *= 0.6;
        }
        let mean = base.iter().sum::<f32>() / base.len() as f32;
        let peak = base.iter().map(|v| (v - mean).abs()).fold(0.0, f32::max).max(1e-6);
        for v in &mut base {
            *v = (*v - mean) / peak;
        }
        let mut levels = vec![base];
        let mut size = SIZE;
        while size > 1 {
            let prev = levels.last().expect("at least one level");
            let half = size / 2;
            let mut next = vec![0f32; half * half];
            for y in 0..half {
                for x in 0..half {
                    let i = 2 * y * size + 2 * x;
                    next[y * half + x] =
                        0.25 * (prev[i] + prev[i + 1] + prev[i + size] + prev[i + size + 1]);
                }
            }
            levels.push(next);
            size = half;
        }
        Self { levels, texel_m }
    }

    /// The mip level for pixels whose ground footprint is `footprint_m` wide (constant along
    /// an image row, so the renderer picks it once per row).
    pub fn level(&self, footprint_m: f32) -> MipLevel<'_> {
        let ratio = (footprint_m / self.texel_m).max(1.0);
        let level = (ratio.log2() as usize).min(self.levels.len() - 1);
        MipLevel {
            texels: &self.levels[level],
            size: SIZE >> level,
            inv_texel: 1.0 / (self.texel_m * (1 << level) as f32),
        }
    }
}

/// One level of a texture's mip chain.
#[derive(Debug, Clone, Copy)]
pub struct MipLevel<'a> {
    texels: &'a [f32],
    size: usize,
    inv_texel: f32,
}

/// A texture position in 16.16 fixed point, wrapping: the texture tiles the plane, so only the
/// position modulo its size matters, and a pixel along an image row is an integer multiply and
/// add from the row's start instead of two float-to-int conversions.
#[derive(Debug, Clone, Copy)]
pub struct TexelPos {
    x: u32,
    y: u32,
}

impl TexelPos {
    /// This position moved by `n` steps of `step` (from [`MipLevel::step`]), wrapping.
    #[inline]
    pub fn advanced(self, step: TexelPos, n: usize) -> Self {
        let n = n as u32;
        Self {
            x: self.x.wrapping_add(step.x.wrapping_mul(n)),
            y: self.y.wrapping_add(step.y.wrapping_mul(n)),
        }
    }

    /// The fixed-point coordinates, `[x, y]`.
    pub fn fixed(self) -> [u32; 2] {
        [self.x, self.y]
    }
}

impl<'a> MipLevel<'a> {
    /// The level's texels, row by row, and its side in texels (a power of two).
    pub fn texels(&self) -> (&'a [f32], usize) {
        (self.texels, self.size)
    }

    /// The fixed-point position of a world point in this level.
    pub fn position(&self, x: f32, y: f32) -> TexelPos {
        let wrap = |v: f32| {
            let texels = (v * self.inv_texel).rem_euclid(self.size as f32);
            (texels * 65536.0) as u32
        };
        TexelPos { x: wrap(x), y: wrap(y) }
    }

    /// The fixed-point step for a world displacement (negative steps wrap around).
    pub fn step(&self, dx: f32, dy: f32) -> TexelPos {
        let fixed = |v: f32| ((v * self.inv_texel * 65536.0).round() as i32).cast_unsigned();
        TexelPos { x: fixed(dx), y: fixed(dy) }
    }

    /// Bilinear sample at a fixed-point position.
    #[inline]
    pub fn sample_at(&self, p: TexelPos) -> f32 {
        let mask = self.size - 1;
        let xi = (p.x >> 16) as usize & mask;
        let yi = (p.y >> 16) as usize & mask;
        let tx = (p.x & 0xFFFF) as f32 * (1.0 / 65536.0);
        let ty = (p.y & 0xFFFF) as f32 * (1.0 / 65536.0);
        let x1 = (xi + 1) & mask;
        let y1 = (yi + 1) & mask;
        let t = self.texels;
        let s = self.size;
        (t[yi * s + xi] * (1.0 - tx) + t[yi * s + x1] * tx) * (1.0 - ty)
            + (t[y1 * s + xi] * (1.0 - tx) + t[y1 * s + x1] * tx) * ty
    }
}

fn smooth(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn far_samples_average_out_near_samples_vary() {
        let tex = NoiseTexture::new(3, 0.05, 5);
        let near: Vec<f32> = (0..200)
            .map(|i| {
                let l = tex.level(0.01);
                l.sample_at(l.position(i as f32 * 0.37, 1.3))
            })
            .collect();
        let far: Vec<f32> = (0..200)
            .map(|i| {
                let l = tex.level(50.0);
                l.sample_at(l.position(i as f32 * 0.37, 1.3))
            })
            .collect();
        let spread = |v: &[f32]| {
            v.iter().copied().fold(f32::MIN, f32::max) - v.iter().copied().fold(f32::MAX, f32::min)
        };
        assert!(spread(&near) > 0.5, "near spread {}", spread(&near));
        assert!(spread(&far) < 0.05, "far spread {}", spread(&far));
    }
}
