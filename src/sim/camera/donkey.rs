//! A donkeycar camera's frames from the renderer's: its 160 x 120 is the 320 x 160 render
//! resized (so stretched to 4:3; the renderer draws one size) and JPEG-encoded again. A tub
//! recorded or exported from the built-in simulator holds exactly these frames, and a model
//! trained on one is driven on the built-in simulator through the same function, so it sees at
//! evaluation what it saw in training.

use image::imageops::{FilterType, resize};

use super::encode_jpeg;

/// donkeycar's default camera size (`IMAGE_W`, `IMAGE_H`), which `donkey train` expects.
pub const DONKEY_FRAME: (u32, u32) = (160, 120);

/// A JPEG frame as a donkeycar camera's: returned as it is when it already is 160 x 120,
/// otherwise decoded, resized (triangle filter) and re-encoded.
pub fn donkey_jpeg(jpeg: &[u8]) -> Result<Vec<u8>, image::ImageError> {
    let decoded = image::load_from_memory_with_format(jpeg, image::ImageFormat::Jpeg)?.to_rgb8();
    let (w, h) = DONKEY_FRAME;
    if decoded.dimensions() == (w, h) {
        return Ok(jpeg.to_vec());
    }
    let resized = resize(&decoded, w, h, FilterType::Triangle);
    Ok(encode_jpeg(resized.as_raw(), w, h).to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_render_becomes_a_160_by_120_jpeg_and_one_of_that_size_is_kept_as_is() {
        let rgb: Vec<u8> = (0..320 * 160 * 3).map(|i| (i % 251) as u8).collect();
        let frame = donkey_jpeg(&encode_jpeg(&rgb, 320, 160)).unwrap();
        let decoded = image::load_from_memory(&frame).unwrap();
        assert_eq!((decoded.width(), decoded.height()), DONKEY_FRAME);
        assert_eq!(donkey_jpeg(&frame).unwrap(), frame);
        assert!(donkey_jpeg(b"not a jpeg").is_err());
    }
}
