//! The camera view: the center camera through ratatui-image, with Unicode half blocks on every
//! terminal and kitty, sixel or iTerm2 graphics where asked for or detected.
//!
//! The encoded image is a render-side cache ([`CameraPane`]), rebuilt only when a new frame or a
//! new area arrives; the app state holds just the RGB pixels, so rendering still reads `&App`.

use std::sync::Arc;

use image::{DynamicImage, RgbImage};
use ratatui::buffer::Buffer;
use ratatui::layout::{Rect, Size};
use ratatui::widgets::Widget;
use ratatui_image::picker::{Picker, ProtocolType};
use ratatui_image::protocol::Protocol;
use ratatui_image::{Image, Resize};

/// The camera image on screen.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraView {
    /// Frame number.
    pub seq: u64,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// RGB8.
    pub rgb: Arc<[u8]>,
}

/// How camera images reach the terminal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Graphics {
    /// Kitty or iTerm2 graphics when the environment says the terminal has them, else half
    /// blocks (never inside tmux or over a terminal that cannot be identified).
    Auto,
    /// Unicode half blocks: works everywhere, including tmux and a plain xterm.
    Halfblocks,
    /// The kitty graphics protocol.
    Kitty,
    /// Sixel graphics.
    Sixel,
    /// iTerm2 inline images.
    Iterm2,
}

impl Graphics {
    /// The protocol to use, from the choice and the environment.
    pub fn resolve(self, env: impl Fn(&str) -> Option<String>) -> ProtocolType {
        match self {
            Self::Halfblocks => ProtocolType::Halfblocks,
            Self::Kitty => ProtocolType::Kitty,
            Self::Sixel => ProtocolType::Sixel,
            Self::Iterm2 => ProtocolType::Iterm2,
            Self::Auto => {
                let term = env("TERM").unwrap_or_default();
                let program = env("TERM_PROGRAM").unwrap_or_default();
                if env("TMUX").is_some() || term.starts_with("screen") || term.starts_with("tmux") {
                    ProtocolType::Halfblocks
                } else if env("KITTY_WINDOW_ID").is_some()
                    || term == "xterm-kitty"
                    || program == "ghostty"
                {
                    ProtocolType::Kitty
                } else if program == "iTerm.app" || program == "WezTerm" {
                    ProtocolType::Iterm2
                } else {
                    ProtocolType::Halfblocks
                }
            }
        }
    }
}

/// The picker and the last encoded frame.
pub struct CameraPane {
    picker: Picker,
    key: Option<(u64, Rect)>,
    encoded: Option<(Protocol, Rect)>,
}

impl std::fmt::Debug for CameraPane {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CameraPane")
            .field("protocol", &self.picker.protocol_type())
            .finish_non_exhaustive()
    }
}

impl CameraPane {
    /// Half blocks: each cell shows two pixels, one above the other.
    pub fn halfblocks() -> Self {
        // A 1x2 "font" makes the image ratatui-image wants exactly one pixel per half block,
        // so the resize below is the only one (its own filter would upscale to 10x20 a cell
        // first and cost milliseconds per frame).
        Self::with_protocol(ProtocolType::Halfblocks, (1, 2))
    }

    /// A graphics protocol with the terminal's font size in pixels.
    pub fn with_protocol(protocol: ProtocolType, font: (u16, u16)) -> Self {
        #[expect(
            deprecated,
            reason = "querying the terminal would race the input thread for stdin"
        )]
        let mut picker = Picker::from_fontsize(font.into());
        picker.set_protocol_type(protocol);
        Self { picker, key: None, encoded: None }
    }

    /// The protocol in use.
    pub fn protocol(&self) -> ProtocolType {
        self.picker.protocol_type()
    }

    /// Draws `view` centered in `area`, keeping its aspect ratio.
    pub fn render(&mut self, view: &CameraView, area: Rect, buf: &mut Buffer) {
        if area.width < 4 || area.height < 2 || view.width == 0 || view.height == 0 {
            return;
        }
        if self.key != Some((view.seq, area)) {
            self.key = Some((view.seq, area));
            self.encoded = self.encode(view, area);
        }
        if let Some((protocol, at)) = &self.encoded {
            Image::new(protocol).render(*at, buf);
        }
    }

    fn encode(&self, view: &CameraView, area: Rect) -> Option<(Protocol, Rect)> {
        let font = self.picker.font_size();
        // Rows that keep the aspect ratio at full width; if too tall, fit the height instead.
        let per_col = f64::from(font.width) * f64::from(view.height)
            / (f64::from(view.width) * f64::from(font.height));
        let (mut cols, mut rows) = (area.width, (f64::from(area.width) * per_col).round() as u16);
        if rows > area.height {
            rows = area.height;
            cols = ((f64::from(rows) / per_col).round() as u16).min(area.width);
        }
        let at = Rect::new(
            area.x + (area.width - cols) / 2,
            area.y + (area.height - rows) / 2,
            cols,
            rows,
        );
        let (w, h) =
            (u32::from(cols) * u32::from(font.width), u32::from(rows) * u32::from(font.height));
        let rgb = RgbImage::from_raw(w, h, resize(view, w, h)?)?;
        let protocol = self
            .picker
            .new_protocol(DynamicImage::ImageRgb8(rgb), Size::new(cols, rows), Resize::Fit(None))
            .ok()?;
        Some((protocol, at))
    }
}

/// Bilinear resize of the camera image to exactly `w` x `h` (`fast_image_resize`, SIMD).
fn resize(view: &CameraView, w: u32, h: u32) -> Option<Vec<u8>> {
    use fast_image_resize::images::{Image as FrImage, ImageRef};
    use fast_image_resize::{FilterType, PixelType, ResizeAlg, ResizeOptions, Resizer};
    let src = ImageRef::new(view.width, view.height, &view.rgb, PixelType::U8x3).ok()?;
    let mut out = vec![0u8; (w * h * 3) as usize];
    let mut dst = FrImage::from_slice_u8(w, h, &mut out, PixelType::U8x3).ok()?;
    let options = ResizeOptions::new().resize_alg(ResizeAlg::Interpolation(FilterType::Bilinear));
    Resizer::new().resize(&src, &mut dst, &options).ok()?;
    Some(out)
}
