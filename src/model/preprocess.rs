//! Camera frame to network input: decode (JPEG) or take raw RGB, crop the sky and the hood,
//! resize to 160 x 80 with bilinear interpolation (as OpenCV's `INTER_LINEAR`, which the
//! reference code uses). Training and inference both go through [`Preprocessor::rgb`], so the
//! two can never disagree; the crop travels in the model file.
//!
//! The result is an [`Input`]: 80 x 160 x 3 bytes (38.4 kB, compact enough to cache a whole
//! dataset), turned into a float tensor for a batch by [`batch_tensor`]. Normalisation happens
//! inside the network.

use candle_core::Tensor;
use fast_image_resize::images::{Image, ImageRef};
use fast_image_resize::{FilterType, PixelType, ResizeAlg, ResizeOptions, Resizer};
use zune_jpeg::JpegDecoder;
use zune_jpeg::zune_core::bytestream::ZCursor;
use zune_jpeg::zune_core::colorspace::ColorSpace;
use zune_jpeg::zune_core::options::DecoderOptions;

use super::pilotnet::{INPUT_HEIGHT, INPUT_WIDTH};

/// Bytes of one [`Input`].
pub const INPUT_BYTES: usize = INPUT_WIDTH * INPUT_HEIGHT * 3;

/// The frames a model takes and the crop applied to them (stored in the model file).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PreprocessSpec {
    /// Camera frame width.
    pub frame_width: u32,
    /// Camera frame height.
    pub frame_height: u32,
    /// First row kept (the sky above is cut).
    pub crop_top: u32,
    /// One past the last row kept (the hood below is cut).
    pub crop_bottom: u32,
}

impl Default for PreprocessSpec {
    /// The reference crop: rows 60..135 of a 320 x 160 frame.
    fn default() -> Self {
        Self { frame_width: 320, frame_height: 160, crop_top: 60, crop_bottom: 135 }
    }
}

impl PreprocessSpec {
    /// The crop for frames of `width` x `height`: the reference crop for the Udacity and
    /// built-in simulators' 320 x 160; for any other size, the bottom rows in the network's
    /// 2:1 aspect (the whole frame when it is wider than that), so the road nearest the car is
    /// kept and nothing is stretched. A donkeycar camera's 160 x 120 keeps rows 40..120: 160 x 80,
    /// the network's input without a resize, the top third (the horizon and above) cut.
    pub fn for_frame(width: u32, height: u32) -> Self {
        if (width, height) == (320, 160) {
            return Self::default();
        }
        let kept = (width / 2).clamp(2, height.max(2));
        Self {
            frame_width: width,
            frame_height: height,
            crop_top: height - kept.min(height),
            crop_bottom: height,
        }
    }

    /// Checks that the crop lies inside the frame and keeps at least two rows.
    pub fn validate(&self) -> Result<(), String> {
        if self.frame_width < 2 || self.frame_height < 2 {
            return Err(format!(
                "frame size {}x{} is too small",
                self.frame_width, self.frame_height
            ));
        }
        if self.crop_top + 2 > self.crop_bottom || self.crop_bottom > self.frame_height {
            return Err(format!(
                "crop rows {}..{} do not fit a {}-row frame",
                self.crop_top, self.crop_bottom, self.frame_height
            ));
        }
        Ok(())
    }
}

/// A preprocessed frame: 80 rows x 160 columns x RGB, row-major.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Input(pub Vec<u8>);

/// What can be wrong with a frame.
#[derive(Debug, thiserror::Error)]
pub enum PreprocessError {
    /// The bytes are not a readable JPEG.
    #[error("not a readable JPEG: {0}")]
    Decode(String),
    /// The frame does not have the size the model was trained on.
    #[error("the frame is {got_width}x{got_height}; the model takes {want_width}x{want_height}")]
    Size {
        /// Frame width.
        got_width: u32,
        /// Frame height.
        got_height: u32,
        /// Expected width.
        want_width: u32,
        /// Expected height.
        want_height: u32,
    },
    /// The RGB buffer is shorter than width x height x 3.
    #[error("an RGB buffer of {got} bytes cannot hold {width}x{height} pixels")]
    Buffer {
        /// Bytes given.
        got: usize,
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
}

/// Rows `first..first + count` of a frame `width` pixels wide.
#[derive(Debug, Clone, Copy)]
pub(super) struct Rows {
    pub width: u32,
    pub first: u32,
    pub count: u32,
}

/// Reusable decoder and resizer state for one thread.
pub struct Preprocessor {
    spec: PreprocessSpec,
    resizer: Resizer,
    decoded: Vec<u8>,
}

impl std::fmt::Debug for Preprocessor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Preprocessor").field("spec", &self.spec).finish_non_exhaustive()
    }
}

impl Preprocessor {
    /// A preprocessor for frames as `spec` describes them.
    pub fn new(spec: PreprocessSpec) -> Self {
        Self { spec, resizer: Resizer::new(), decoded: Vec::new() }
    }

    /// The spec.
    pub fn spec(&self) -> PreprocessSpec {
        self.spec
    }

    /// JPEG bytes (any colour type; the Unity sim's and pitwall's are baseline RGB) to input.
    pub fn jpeg(&mut self, bytes: &[u8]) -> Result<Input, PreprocessError> {
        let (width, height) = (self.spec.frame_width, self.spec.frame_height);
        self.jpeg_rows(bytes, Rows { width, first: 0, count: height })
    }

    /// A JPEG of `rows` of a frame (all of it, or a band that covers every row the crop's
    /// resize reads) to input.
    pub(super) fn jpeg_rows(&mut self, bytes: &[u8], rows: Rows) -> Result<Input, PreprocessError> {
        let mut decoded = std::mem::take(&mut self.decoded);
        let result = decode_jpeg_into(bytes, (rows.width, rows.count), &mut decoded)
            .and_then(|()| self.crop_resize(rows, &decoded));
        self.decoded = decoded;
        result
    }

    /// Raw RGB (row-major, 3 bytes a pixel) to input: crop, then bilinear resize.
    pub fn rgb(&mut self, width: u32, height: u32, rgb: &[u8]) -> Result<Input, PreprocessError> {
        self.check_size(width, height)?;
        self.crop_resize(Rows { width, first: 0, count: height }, rgb)
    }

    /// The crop and resize of `rgb`, which holds `rows` of the frame.
    pub(super) fn crop_resize(&mut self, rows: Rows, rgb: &[u8]) -> Result<Input, PreprocessError> {
        let Rows { width, first, count } = rows;
        let s = self.spec;
        let src = ImageRef::new(width, count, rgb, PixelType::U8x3).map_err(|_| {
            PreprocessError::Buffer { got: rgb.len(), width, height: s.frame_height }
        })?;
        let mut out = vec![0u8; INPUT_BYTES];
        let mut dst = Image::from_slice_u8(
            INPUT_WIDTH as u32,
            INPUT_HEIGHT as u32,
            &mut out,
            PixelType::U8x3,
        )
        .map_err(|_| PreprocessError::Buffer { got: INPUT_BYTES, width, height: count })?;
        let options =
            ResizeOptions::new().resize_alg(ResizeAlg::Interpolation(FilterType::Bilinear)).crop(
                0.0,
                f64::from(s.crop_top - first),
                f64::from(width),
                f64::from(s.crop_bottom - s.crop_top),
            );
        self.resizer
            .resize(&src, &mut dst, &options)
            .map_err(|e| PreprocessError::Decode(format!("resize: {e}")))?;
        Ok(Input(out))
    }

    pub(super) fn check_size(&self, width: u32, height: u32) -> Result<(), PreprocessError> {
        if (width, height) == (self.spec.frame_width, self.spec.frame_height) {
            Ok(())
        } else {
            Err(PreprocessError::Size {
                got_width: width,
                got_height: height,
                want_width: self.spec.frame_width,
                want_height: self.spec.frame_height,
            })
        }
    }
}

/// Decodes JPEG `bytes` of `size` (width, height) pixels into `out` as RGB8; another size is an
/// error.
pub(super) fn decode_jpeg_into(
    bytes: &[u8],
    size: (u32, u32),
    out: &mut Vec<u8>,
) -> Result<(), PreprocessError> {
    let options = DecoderOptions::default().jpeg_set_out_colorspace(ColorSpace::RGB);
    let mut decoder = JpegDecoder::new_with_options(ZCursor::new(bytes), options);
    decoder.decode_headers().map_err(|e| PreprocessError::Decode(e.to_string()))?;
    let (width, height) = decoder
        .info()
        .map(|i| (u32::from(i.width), u32::from(i.height)))
        .ok_or_else(|| PreprocessError::Decode("no image header".into()))?;
    if (width, height) != size {
        return Err(PreprocessError::Size {
            got_width: width,
            got_height: height,
            want_width: size.0,
            want_height: size.1,
        });
    }
    let len = decoder
        .output_buffer_size()
        .ok_or_else(|| PreprocessError::Decode("no image header".into()))?;
    out.resize(len, 0);
    decoder.decode_into(out).map_err(|e| PreprocessError::Decode(e.to_string()))
}

/// Inputs to one (n, 3, 80, 160) float tensor of pixel values 0..255 (channels first, as
/// the network takes them).
pub fn batch_tensor<'a>(
    inputs: impl IntoIterator<Item = &'a Input>,
) -> candle_core::Result<Tensor> {
    let plane = INPUT_WIDTH * INPUT_HEIGHT;
    let mut data = Vec::new();
    let mut n = 0;
    for input in inputs {
        let start = data.len();
        data.resize(start + 3 * plane, 0.0f32);
        let chw = &mut data[start..];
        for (p, px) in input.0.chunks_exact(3).enumerate() {
            chw[p] = f32::from(px[0]);
            chw[plane + p] = f32::from(px[1]);
            chw[2 * plane + p] = f32::from(px[2]);
        }
        n += 1;
    }
    Tensor::from_vec(data, (n, 3, INPUT_HEIGHT, INPUT_WIDTH), &crate::model::device())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frame whose red channel is the column, green the row, blue constant.
    fn gradient() -> Vec<u8> {
        let mut rgb = Vec::new();
        for y in 0..160u32 {
            for x in 0..320u32 {
                rgb.extend_from_slice(&[(x * 255 / 319) as u8, y as u8, 77]);
            }
        }
        rgb
    }

    #[test]
    fn crop_and_resize_of_a_known_frame_give_known_values() {
        let mut p = Preprocessor::new(PreprocessSpec::default());
        let input = p.rgb(320, 160, &gradient()).unwrap();
        let px = |x: usize, y: usize| &input.0[(y * INPUT_WIDTH + x) * 3..][..3];
        // Blue is constant, so any interpolation keeps it.
        assert!((0..80).all(|y| (0..160).all(|x| px(x, y)[2] == 77)));
        // Green is the source row: output row y samples source row 60 + (y + 0.5) * 75/80 - 0.5.
        for y in [0usize, 10, 40, 79] {
            let want = 60.0 + (y as f64 + 0.5) * 75.0 / 80.0 - 0.5;
            let got = f64::from(px(80, y)[1]);
            assert!((got - want.clamp(60.0, 134.0)).abs() <= 1.0, "row {y}: {got} vs {want}");
        }
        // Red is the column: output column x averages source columns 2x and 2x + 1.
        for x in [0usize, 1, 80, 159] {
            let want = (2.0 * x as f64 + 0.5) * 255.0 / 319.0;
            let got = f64::from(px(x, 40)[0]);
            assert!((got - want).abs() <= 1.0, "column {x}: {got} vs {want}");
        }
    }

    #[test]
    fn each_frame_size_gets_a_crop_that_fits_it() {
        assert_eq!(PreprocessSpec::for_frame(320, 160), PreprocessSpec::default());
        let donkey = PreprocessSpec::for_frame(160, 120);
        assert_eq!((donkey.crop_top, donkey.crop_bottom), (40, 120));
        let wide = PreprocessSpec::for_frame(640, 200);
        assert_eq!((wide.crop_top, wide.crop_bottom), (0, 200));
        for (w, h) in [(160, 120), (640, 480), (64, 64), (2, 2), (1000, 10)] {
            assert!(PreprocessSpec::for_frame(w, h).validate().is_ok(), "{w}x{h}");
        }
        let rgb = vec![90u8; 160 * 120 * 3];
        let input = Preprocessor::new(donkey).rgb(160, 120, &rgb).unwrap();
        assert_eq!(input.0.len(), INPUT_BYTES);
    }

    #[test]
    fn jpeg_and_raw_paths_agree_within_jpeg_error() {
        let rgb = gradient();
        let jpeg = crate::sim::camera::encode_jpeg(&rgb, 320, 160);
        let mut p = Preprocessor::new(PreprocessSpec::default());
        let a = p.rgb(320, 160, &rgb).unwrap();
        let b = p.jpeg(&jpeg).unwrap();
        let mean_abs: f64 =
            a.0.iter().zip(&b.0).map(|(x, y)| f64::from(x.abs_diff(*y))).sum::<f64>()
                / a.0.len() as f64;
        assert!(mean_abs < 2.0, "mean absolute difference {mean_abs}");
    }

    #[test]
    fn bad_frames_are_clear_errors() {
        let mut p = Preprocessor::new(PreprocessSpec::default());
        let e = p.jpeg(b"not a jpeg").unwrap_err().to_string();
        assert!(e.contains("not a readable JPEG"), "{e}");
        let small = crate::sim::camera::encode_jpeg(&[0; 64 * 32 * 3], 64, 32);
        let e = p.jpeg(&small).unwrap_err().to_string();
        assert!(e.contains("64x32; the model takes 320x160"), "{e}");
        let e = p.rgb(320, 160, &[0; 100]).unwrap_err().to_string();
        assert!(e.contains("100 bytes"), "{e}");
    }

    #[test]
    fn batches_are_channels_first() {
        let mut bytes = vec![0u8; INPUT_BYTES];
        bytes[(3 * INPUT_WIDTH + 5) * 3..][..3].copy_from_slice(&[10, 20, 30]);
        let t = batch_tensor([&Input(bytes.clone()), &Input(bytes)]).unwrap();
        assert_eq!(t.dims(), [2, 3, 80, 160]);
        let v: Vec<f32> = t.get(1).unwrap().flatten_all().unwrap().to_vec1().unwrap();
        let plane = INPUT_WIDTH * INPUT_HEIGHT;
        let at = 3 * INPUT_WIDTH + 5;
        assert_eq!([v[at], v[plane + at], v[2 * plane + at]], [10.0, 20.0, 30.0]);
    }
}
