//! The software renderer of the three dashboard cameras.
//!
//! ```text
//!  row 0   ┌──────────────────────────────┐  sky gradient, hills on the horizon (rotation cue)
//!          │            hills             │
//!  ~row 57 ├──────────── horizon ─────────┤  far field: mip-mapped texture, box-filtered lines
//!          │   walls   road   trees/boards│  rows 60..135: the reference crop sees the road
//!  ~row 140├──────────── hood ────────────┤
//!  row 159 └──────────────────────────────┘
//! ```
//!
//! Flat ground, zero roll: every pixel row is a line on the ground, so world positions along a
//! row are linear in the column and cost two additions each. Each pixel is shaded from the
//! `(s, d)` of its four corners (from the track's lookup grid), and every feature (lane lines,
//! dashes, curbs, wall tops, sprite edges) is drawn with its exact box-filtered coverage of the
//! pixel. That is what keeps distant lines from shimmering from frame to frame: a line narrower
//! than a pixel is drawn as a faint, steady blend instead of flickering on and off.
//!
//! Speed: an image is painted as eight independent vertical strips taken from a queue by two
//! threads (walls are traced per column, sprites clipped per strip), and texture positions step
//! in fixed point along each row. About 1.3 ms per camera on two cores (`pitwall bench`).

pub mod donkey;
mod ground;
mod ground_map;
mod lanes;
mod lens;
mod light;
mod motion;
mod scene;
mod shadows;
mod sky;
mod texture;
mod verge;
mod view;
mod wear;

pub use lens::Moment;
use light::Look;

use std::sync::Arc;

use super::controls::CameraImage;
use super::track::Track;
use texture::NoiseTexture;
use view::{View, cover_with, coverage, lerp3, periodic_coverage};

/// Image width, as the Udacity simulator's cameras.
pub const WIDTH: usize = 320;
/// Image height.
pub const HEIGHT: usize = 160;
/// JPEG quality of delivered frames (the Udacity sim's images are about this).
pub const JPEG_QUALITY: u8 = 75;

/// Which dashboard camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraId {
    /// Center of the dashboard.
    Center,
    /// Offset to the left.
    Left,
    /// Offset to the right.
    Right,
}

impl CameraId {
    /// All three, in Udacity column order.
    pub const ALL: [Self; 3] = [Self::Center, Self::Left, Self::Right];

    /// Lower-case name, as in Udacity image file names.
    pub fn name(self) -> &'static str {
        match self {
            Self::Center => "center",
            Self::Left => "left",
            Self::Right => "right",
        }
    }
}

/// Where a camera sits on the car and how it sees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraSpec {
    /// Ahead of the car's centre.
    pub forward_m: f64,
    /// To the right of the car's centre (negative: left).
    pub right_m: f64,
    /// Above the ground.
    pub height_m: f64,
    /// Downward tilt.
    pub pitch_deg: f64,
    /// Focal length in pixels (138.6 px is the Unity default 60-degree vertical field of view).
    pub focal_px: f64,
}

impl CameraSpec {
    /// The rig of the Udacity car: three cameras on the dashboard, left and right 0.8 m aside.
    pub fn dashboard(id: CameraId) -> Self {
        let right_m = match id {
            CameraId::Center => 0.0,
            CameraId::Left => -0.8,
            CameraId::Right => 0.8,
        };
        Self { forward_m: 0.4, right_m, height_m: 1.35, pitch_deg: 9.5, focal_px: 138.6 }
    }
}

/// A camera pose in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// World position of the car's centre.
    pub x: f64,
    /// World position of the car's centre.
    pub y: f64,
    /// Heading, radians counterclockwise from +x.
    pub heading: f64,
}

/// Renders camera images; owns its scratch buffers so a frame allocates only its output.
#[derive(Debug)]
pub struct Renderer {
    textures: Textures,
    strips: [Strip; STRIPS],
    /// The look last painted, and what it was painted for (track and look).
    look: Option<(u64, Arc<Look>)>,
    /// A copy of the painted frame that its motion resamples.
    unmoved: Vec<motion::Texel>,
}

/// Vertical strips an image is painted in.
const STRIPS: usize = 8;
const STRIP_WIDTH: usize = WIDTH / STRIPS;

/// What every strip of one frame reads.
struct FrameParts<'a> {
    textures: &'a Textures,
    track: &'a Track,
    look: &'a Look,
    sensor: &'a lens::Sensor,
    view: &'a View,
    spec: &'a CameraSpec,
    visible: &'a [usize],
}

/// Where a strip's finished rows go: RGB8 rows, and for a frame that moves, the same pixels
/// as the motion pass's texels (no rows for a still frame).
struct StripOut<'a> {
    rgb: Vec<&'a mut [u8]>,
    texels: Vec<&'a mut [motion::Texel]>,
}

/// Image rows cut into the [`STRIPS`] vertical strips' pieces of `piece_len` elements each:
/// per strip, its piece of every row, top to bottom.
fn into_strips<'a, T>(
    rows: impl Iterator<Item = &'a mut [T]>,
    piece_len: usize,
) -> Vec<Vec<&'a mut [T]>> {
    let mut strips: Vec<Vec<&mut [T]>> = (0..STRIPS).map(|_| Vec::with_capacity(HEIGHT)).collect();
    for row in rows {
        for (strip_rows, piece) in strips.iter_mut().zip(row.chunks_exact_mut(piece_len)) {
            strip_rows.push(piece);
        }
    }
    strips
}

/// Paints one vertical strip, walls, sprites and all, and writes it out as RGB8 rows.
fn paint_strip(
    f: &FrameParts<'_>,
    cols: std::ops::Range<usize>,
    strip: &mut Strip,
    out: StripOut<'_>,
) {
    strip.pixels.resize(cols.len() * HEIGHT, [0.0; 3]);
    strip.walls.resize(cols.len(), scene::WallHit::NONE);
    scene::trace_walls(f.track, f.view, cols.start, &mut strip.walls);
    let hood_row = scene::hood_full_row(f.spec, cols.clone());
    let mut band = Band { cols, hood_row, pixels: &mut strip.pixels };
    ground::draw_sky_and_ground(f.textures, f.look, &mut strip.scratch, f.track, f.view, &mut band);
    scene::paint_walls(f.track, f.look, f.view, &strip.walls, &mut band);
    scene::draw_objects(f.track, f.look, f.view, f.visible, &strip.walls, &mut band);
    scene::draw_hood(f.spec, f.look, &mut band);
    let width = band.cols.len();
    let first = band.cols.start;
    let mut texel_rows = out.texels.into_iter();
    for (v, o) in out.rgb.into_iter().enumerate() {
        let row = &mut band.pixels[v * width..(v + 1) * width];
        let texels = texel_rows.next().unwrap_or_default();
        f.sensor.finish_row(v, first, row, o, texels);
    }
}

/// A channel's value in 0..=1 as a byte: `((x * 255 + 0.5) as i32).clamp(0, 255)`, the same
/// byte for every `f32` (NaN gives 0), in operations that vectorise. Rust's `as` from a float
/// saturates and maps NaN to 0, which x86 does with scalar tests per value; clamped first, the
/// value is floored exactly by rounding it to an integer with 2^23 added (the float's spacing
/// there is 1) and stepping down where that rounded up.
#[inline]
#[expect(clippy::manual_clamp, reason = "clamp keeps a NaN, which must become 0 here")]
fn channel_byte(x: f32) -> u8 {
    const SHIFT: f32 = 8_388_608.0;
    let y = (x * 255.0 + 0.5).max(0.0).min(255.0);
    let shifted = y + SHIFT;
    let rounded_up = shifted - SHIFT > y;
    ((shifted.to_bits() - SHIFT.to_bits()) as u8).wrapping_sub(u8::from(rounded_up))
}

/// What a thread works in while it paints one strip of the image.
#[derive(Debug, Default)]
struct Strip {
    pixels: Vec<[f32; 3]>,
    scratch: ground::Scratch,
    walls: Vec<scene::WallHit>,
}

/// A vertical strip of the image (all rows, columns `cols`) that one thread paints.
struct Band<'a> {
    cols: std::ops::Range<usize>,
    /// Rows from here down are wholly under the hood.
    hood_row: usize,
    /// Row-major, `cols.len()` pixels a row.
    pixels: &'a mut [[f32; 3]],
}

impl Band<'_> {
    /// Row `v` of the strip.
    #[inline]
    fn row(&mut self, v: usize) -> &mut [[f32; 3]] {
        let w = self.cols.len();
        &mut self.pixels[v * w..(v + 1) * w]
    }

    /// The pixel at image row `v`, image column `u` (which must lie in the strip).
    #[inline]
    fn px(&mut self, v: usize, u: usize) -> &mut [f32; 3] {
        &mut self.pixels[v * self.cols.len() + (u - self.cols.start)]
    }
}

impl Default for Renderer {
    fn default() -> Self {
        Self::new()
    }
}

impl Renderer {
    /// A renderer with its textures built.
    pub fn new() -> Self {
        Self {
            textures: Textures {
                asphalt: NoiseTexture::new(0xA5F, 0.04, 6),
                grass: NoiseTexture::new(0x6A55, 0.08, 6),
            },
            strips: Default::default(),
            look: None,
            unmoved: Vec::new(),
        }
    }

    /// The look of lap `lap` of the track's world, from the last frame's when it is the same.
    fn look_for(&mut self, track: &Track, lap: u32) -> Arc<Look> {
        let drawn = track.world.look(lap);
        let key = drawn.key ^ ground_map::track_key(track).rotate_left(17);
        match &self.look {
            Some((k, look)) if *k == key => look.clone(),
            _ => {
                let look = Arc::new(Look::new(track, &drawn));
                self.look = Some((key, look.clone()));
                look
            }
        }
    }

    /// Renders one camera of a car at `pose` into `rgb` (RGB8, `WIDTH * HEIGHT * 3` bytes), at
    /// the start of the first lap, standing still.
    ///
    /// # Panics
    /// If `rgb` has the wrong size, or the OS refuses the helper thread.
    pub fn render_into(&mut self, track: &Track, pose: Pose, spec: &CameraSpec, rgb: &mut [u8]) {
        self.render_into_at(track, pose, Moment::default(), spec, rgb);
    }

    /// Renders one camera of a car at `pose` at `moment` into `rgb` (RGB8).
    ///
    /// # Panics
    /// If `rgb` has the wrong size, or the OS refuses the helper thread.
    pub fn render_into_at(
        &mut self,
        track: &Track,
        pose: Pose,
        moment: Moment,
        spec: &CameraSpec,
        rgb: &mut [u8],
    ) {
        assert_eq!(rgb.len(), WIDTH * HEIGHT * 3, "render target must be {WIDTH}x{HEIGHT} RGB");
        let look = self.look_for(track, moment.lap);
        let spec = lens::bounced(spec, &look, moment);
        let view = View::new(pose, &spec);
        let sensor = lens::Sensor::new(&look, &view, &spec, moment);
        let motion = motion::Motion::new(&look, &view, &spec, moment);
        let _ = track.field();
        let visible = scene::visible_objects(track, &view);
        // Vertical strips, taken from a shared queue by this thread and one scoped helper.
        // Strips need nothing from each other, so there is no barrier but the end; and because
        // they are small, a thread that the OS pre-empts (for the JPEG encoder, say) just takes
        // fewer of them.
        let rows = into_strips(rgb.chunks_exact_mut(WIDTH * 3), STRIP_WIDTH * 3);
        // A frame that moves has its painted pixels copied as texels by the strips, in
        // parallel, rather than by the motion pass on one thread.
        let mut texel_rows: Vec<Vec<&mut [motion::Texel]>> = Vec::new();
        if motion.is_some() {
            self.unmoved.resize(WIDTH * HEIGHT, motion::Texel::zero());
            texel_rows = into_strips(self.unmoved.chunks_exact_mut(WIDTH), STRIP_WIDTH);
        }
        texel_rows.resize_with(STRIPS, Vec::new);
        let outs = rows.into_iter().zip(texel_rows).map(|(rgb, texels)| StripOut { rgb, texels });
        let jobs: Vec<_> = self.strips.iter_mut().zip(outs).enumerate().collect();
        let queue = std::sync::Mutex::new(jobs);
        let parts = FrameParts {
            textures: &self.textures,
            track,
            look: &look,
            sensor: &sensor,
            view: &view,
            spec: &spec,
            visible: &visible,
        };
        let work = || {
            loop {
                let job = queue.lock().expect("a render thread panicked").pop();
                let Some((i, (strip, out))) = job else { break };
                paint_strip(&parts, i * STRIP_WIDTH..(i + 1) * STRIP_WIDTH, strip, out);
            }
        };
        // One core (`--threads 1`, or a sweep's share) renders on this thread alone.
        if crate::threads::cores() < 2 {
            work();
        } else {
            // The helper is a thread of rayon's pool, started once, not one per frame.
            rayon::in_place_scope(|scope| {
                scope.spawn(|_| work());
                work();
            });
        }
        if let Some(motion) = motion {
            motion.apply(rgb, &self.unmoved);
        }
    }

    /// Renders one camera, optionally JPEG-encoding it, at the start of the first lap.
    pub fn render(&mut self, track: &Track, pose: Pose, id: CameraId, jpeg: bool) -> CameraImage {
        self.render_at(track, pose, Moment::default(), id, jpeg)
    }

    /// Renders camera `id` of the world's rig at `moment`, optionally JPEG-encoding it at the
    /// world's quality.
    pub fn render_at(
        &mut self,
        track: &Track,
        pose: Pose,
        moment: Moment,
        id: CameraId,
        jpeg: bool,
    ) -> CameraImage {
        let look = self.look_for(track, moment.lap);
        let spec = lens::rig(CameraSpec::dashboard(id), id, &look);
        let mut rgb = vec![0u8; WIDTH * HEIGHT * 3];
        self.render_into_at(track, pose, moment, &spec, &mut rgb);
        let quality = look.world.jpeg_quality;
        let jpeg = jpeg.then(|| encode_jpeg_at(&rgb, WIDTH as u32, HEIGHT as u32, quality));
        CameraImage {
            width: WIDTH as u32,
            height: HEIGHT as u32,
            rgb: rgb.into(),
            jpeg,
            jpeg_quality: quality,
        }
    }
}

/// The ground textures.
#[derive(Debug)]
struct Textures {
    asphalt: NoiseTexture,
    grass: NoiseTexture,
}

/// JPEG-encodes an RGB8 image at [`JPEG_QUALITY`] (4:2:0, as the Unity simulator's frames).
///
/// # Panics
/// If `rgb` is not `width * height * 3` bytes or a side is 65536 pixels or more.
///
/// jpeg-encoder rather than image's encoder: measured at about a third of the time per frame
/// on this machine (AVX2 at run time, portable code otherwise), and the center camera is encoded
/// every frame of every headless run.
pub fn encode_jpeg(rgb: &[u8], width: u32, height: u32) -> Arc<[u8]> {
    encode_jpeg_at(rgb, width, height, JPEG_QUALITY)
}

/// [`encode_jpeg`] at another quality (1 to 100).
///
/// # Panics
/// As [`encode_jpeg`].
pub fn encode_jpeg_at(rgb: &[u8], width: u32, height: u32, quality: u8) -> Arc<[u8]> {
    let mut out = Vec::with_capacity(16 * 1024);
    let encoder = jpeg_encoder::Encoder::new(&mut out, quality);
    let w = u16::try_from(width).expect("camera images are far below 65536 pixels wide");
    let h = u16::try_from(height).expect("camera images are far below 65536 pixels high");
    encoder
        .encode(rgb, w, h, jpeg_encoder::ColorType::Rgb)
        .expect("encoding a well-formed RGB buffer into memory cannot fail");
    out.into()
}

#[cfg(test)]
mod tests;
