//! A raw frame as a model sees it once it has been recorded: the JPEG round trip that every
//! training frame went through, done for only the rows that the crop and resize read.
//!
//! A model is trained on JPEGs, so a model driving the built-in simulator must see each frame
//! through the same encoder and decoder, or its input would differ from what it learned on.
//! Encoding and decoding a whole frame costs as much as a fifth of a headless evaluation's
//! frame; the crop keeps fewer than half the rows. JPEG codes blocks of 16 rows (8 with chroma
//! at full height) independently, except that the decoder's chroma upsampling blends each
//! band's first and last row with the neighbouring block row: a band of whole block rows
//! reaching at least one row past the resize's reach on either side decodes to the very same
//! bytes as those rows of the whole frame's JPEG. The tests below check exactly that, byte for
//! byte, on rendered frames, noise and every crop shape.

use std::ops::Range;

use super::pilotnet::INPUT_HEIGHT;
use super::preprocess::{
    Input, PreprocessError, PreprocessSpec, Preprocessor, Rows, decode_jpeg_into,
};
use crate::sim::camera::encode_jpeg_at;

/// Rows of a JPEG block row at 4:2:0 chroma subsampling (the largest a baseline JPEG uses).
const BLOCK_ROWS: u32 = 16;

/// The band of the frame's rows to encode so that the crop's resize reads only rows that
/// decode exactly as in the whole frame's JPEG: whole block rows, with one row more than the
/// resize's reach above and below the crop (or the frame's own edge).
pub fn recorded_band(spec: PreprocessSpec) -> Range<u32> {
    // Bilinear resampling reads one source row either side of a sample when it enlarges, and
    // as many as the scale when it shrinks; one more for rounding at the crop's edge.
    let crop_rows = spec.crop_bottom - spec.crop_top;
    let reach = crop_rows.div_ceil(INPUT_HEIGHT as u32).max(1) + 1;
    // The band's first and last row can differ from the frame's (its chroma lacks the next
    // block row), so the rows read stop short of them.
    let top = match spec.crop_top.checked_sub(reach + 1) {
        Some(row) => row / BLOCK_ROWS * BLOCK_ROWS,
        None => 0,
    };
    let bottom = (spec.crop_bottom + reach + 1).div_ceil(BLOCK_ROWS) * BLOCK_ROWS;
    top..bottom.min(spec.frame_height)
}

impl Preprocessor {
    /// Raw RGB (a whole frame) to the input that its recording as a JPEG at `quality` gives,
    /// exactly: the band [`recorded_band`] names is encoded with the recorder's encoder and
    /// decoded as a recorded frame is, and the crop is taken from it. On a pool thread with a
    /// core to spare ([`crate::threads::on_pool`]) the band's two halves are coded side by side.
    pub fn rgb_as_recorded(
        &mut self,
        width: u32,
        height: u32,
        rgb: &[u8],
        quality: u8,
    ) -> Result<Input, PreprocessError> {
        let split = crate::threads::cores() >= 2 && rayon::current_thread_index().is_some();
        self.round_trip((width, height, rgb), quality, split)
    }

    /// [`Self::rgb_as_recorded`], the band coded in two halves side by side when `split`.
    fn round_trip(
        &mut self,
        (width, height, rgb): (u32, u32, &[u8]),
        quality: u8,
        split: bool,
    ) -> Result<Input, PreprocessError> {
        self.check_size(width, height)?;
        let row_bytes = width as usize * 3;
        if rgb.len() < row_bytes * height as usize {
            return Err(PreprocessError::Buffer { got: rgb.len(), width, height });
        }
        let band = recorded_band(self.spec());
        let band_rows = Rows { width, first: band.start, count: band.len() as u32 };
        let jpeg = |rows: &Range<u32>| {
            let pixels = &rgb[rows.start as usize * row_bytes..rows.end as usize * row_bytes];
            encode_jpeg_at(pixels, width, rows.len() as u32, quality)
        };
        let blocks = band.len() as u32 / BLOCK_ROWS;
        if !split || blocks < 4 {
            return self.jpeg_rows(&jpeg(&band), band_rows);
        }
        // Halves that overlap by a block row, each its own JPEG: the upper one's rows down to
        // `middle` and the lower one's below it are none of them a half's first or last row,
        // so all decode as in the whole band.
        let middle = band.start + blocks / 2 * BLOCK_ROWS;
        let (upper, lower) = (band.start..middle + BLOCK_ROWS, middle..band.end);
        // The upper half is decoded into room for the whole band, which the lower half's rows
        // then complete in place.
        let coded = |rows: Range<u32>, room: usize| -> Result<Vec<u8>, PreprocessError> {
            let mut out = Vec::with_capacity(room);
            decode_jpeg_into(&jpeg(&rows), (width, rows.len() as u32), &mut out)?;
            Ok(out)
        };
        let (pixels, lower_rgb) =
            rayon::join(|| coded(upper, band.len() * row_bytes), || coded(lower, 0));
        let (mut pixels, lower_rgb) = (pixels?, lower_rgb?);
        pixels.truncate((middle - band.start + 1) as usize * row_bytes);
        pixels.extend_from_slice(&lower_rgb[row_bytes..]);
        self.crop_resize(band_rows, &pixels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::camera::{CameraId, Pose, Renderer};
    use crate::sim::rng::SplitMix64;
    use crate::sim::track::{Track, TrackPoint};
    use crate::sim::world::{World, WorldPreset};

    /// The whole round trip against the band's, in one piece and in two, for one frame: the
    /// same bytes.
    fn same_as_whole(spec: PreprocessSpec, rgb: &[u8], quality: u8, what: &str) {
        let (width, height) = (spec.frame_width, spec.frame_height);
        let mut p = Preprocessor::new(spec);
        let whole = p.jpeg(&encode_jpeg_at(rgb, width, height, quality)).unwrap();
        for split in [false, true] {
            let band = p.round_trip((width, height, rgb), quality, split).unwrap();
            assert!(
                whole == band,
                "{what}: {width}x{height} crop {spec:?} at quality {quality} (split {split}) differs"
            );
        }
    }

    fn noise(w: u32, h: u32, seed: u64) -> Vec<u8> {
        let mut rng = SplitMix64::new(seed);
        (0..w * h * 3).map(|_| (rng.next_u64() >> 56) as u8).collect()
    }

    #[test]
    fn the_reference_crop_reads_a_band_of_whole_block_rows() {
        let band = recorded_band(PreprocessSpec::default());
        assert_eq!(band, 48..144);
        let donkey = recorded_band(PreprocessSpec::for_frame(160, 120));
        assert_eq!(donkey, 32..120);
    }

    #[test]
    fn rendered_frames_decode_to_the_same_input_as_their_whole_jpeg() {
        let spec = PreprocessSpec::default();
        let mut renderer = Renderer::new();
        let worlds = [
            ("speedway", WorldPreset::Clean),
            ("technical", WorldPreset::Realistic),
            ("lake", WorldPreset::Hard),
        ];
        for (name, world) in worlds {
            let mut track = (*Track::builtin(name).unwrap()).clone();
            track.world = World::preset(world);
            for i in 0..4 {
                let s = track.length() * f64::from(i) / 4.0;
                let p = track.line.world(TrackPoint { s, d: 0.5 * f64::from(i) - 1.0 });
                let pose = Pose { x: p[0], y: p[1], heading: track.line.heading_at(s) };
                for id in [CameraId::Center, CameraId::Left] {
                    let image = renderer.render(&track, pose, id, false);
                    for quality in [75, 40, 95] {
                        same_as_whole(spec, &image.rgb, quality, &format!("{name} {world:?} {i}"));
                    }
                }
            }
        }
    }

    #[test]
    fn noise_decodes_to_the_same_input_for_every_crop_shape() {
        let sizes =
            [(320, 160), (160, 120), (640, 480), (64, 64), (320, 100), (200, 37), (48, 300)];
        for (seed, (w, h)) in sizes.into_iter().enumerate() {
            let spec = PreprocessSpec::for_frame(w, h);
            let rgb = noise(w, h, seed as u64);
            same_as_whole(spec, &rgb, 75, "noise");
            // Crops away from the frame's edges too.
            for (top, bottom) in [(h / 3, h - h / 5), (1, h - 1), (h / 2 - 1, h / 2 + 1), (17, h)] {
                if top + 2 <= bottom && bottom <= h {
                    let crop = PreprocessSpec { crop_top: top, crop_bottom: bottom, ..spec };
                    same_as_whole(crop, &rgb, 60, "noise, inner crop");
                }
            }
        }
    }

    #[test]
    fn a_short_buffer_or_another_size_is_an_error() {
        let mut p = Preprocessor::new(PreprocessSpec::default());
        let e = p.rgb_as_recorded(320, 160, &[0; 100], 75).unwrap_err().to_string();
        assert!(e.contains("100 bytes"), "{e}");
        let e = p.rgb_as_recorded(64, 32, &[0; 64 * 32 * 3], 75).unwrap_err().to_string();
        assert!(e.contains("64x32; the model takes 320x160"), "{e}");
    }
}
