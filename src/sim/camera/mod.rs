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
mod scene;
mod texture;

use std::sync::Arc;

use super::controls::CameraImage;
use super::track::Track;
use texture::NoiseTexture;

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
}

/// Vertical strips an image is painted in.
const STRIPS: usize = 8;
const STRIP_WIDTH: usize = WIDTH / STRIPS;

/// Paints one vertical strip, walls, sprites and all, and writes it out as RGB8 rows.
#[expect(
    clippy::too_many_arguments,
    reason = "the strip worker reads each of these once; a struct would only rename them"
)]
fn paint_strip(
    textures: &Textures,
    track: &Track,
    view: &View,
    spec: &CameraSpec,
    visible: &[usize],
    cols: std::ops::Range<usize>,
    strip: &mut Strip,
    out: Vec<&mut [u8]>,
) {
    strip.pixels.resize(cols.len() * HEIGHT, [0.0; 3]);
    strip.walls.resize(cols.len(), scene::WallHit { t: f32::INFINITY, s: 0.0 });
    scene::trace_walls(track, view, cols.start, &mut strip.walls);
    let hood_row = scene::hood_full_row(spec, cols.clone());
    let mut band = Band { cols, hood_row, pixels: &mut strip.pixels };
    ground::draw_sky_and_ground(textures, &mut strip.scratch, track, view, &mut band);
    scene::paint_walls(track, view, &strip.walls, &mut band);
    scene::draw_objects(track, view, visible, &strip.walls, &mut band);
    scene::draw_hood(spec, &mut band);
    let width = band.cols.len();
    for (v, o) in out.into_iter().enumerate() {
        for (px, c) in band.pixels[v * width..(v + 1) * width].iter().zip(o.chunks_exact_mut(3)) {
            // Through i32: the float-to-int conversion vectorises, the integer clamp is cheap.
            for k in 0..3 {
                c[k] = ((px[k] * 255.0 + 0.5) as i32).clamp(0, 255) as u8;
            }
        }
    }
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
        }
    }

    /// Renders one camera of a car at `pose` into `rgb` (RGB8, `WIDTH * HEIGHT * 3` bytes).
    ///
    /// # Panics
    /// If `rgb` has the wrong size, or the OS refuses the helper thread.
    pub fn render_into(&mut self, track: &Track, pose: Pose, spec: &CameraSpec, rgb: &mut [u8]) {
        assert_eq!(rgb.len(), WIDTH * HEIGHT * 3, "render target must be {WIDTH}x{HEIGHT} RGB");
        let view = View::new(pose, spec);
        let _ = track.field();
        let visible = scene::visible_objects(track, &view);
        // Vertical strips, taken from a shared queue by this thread and one scoped helper.
        // Strips need nothing from each other, so there is no barrier but the end; and because
        // they are small, a thread that the OS pre-empts (for the JPEG encoder, say) just takes
        // fewer of them.
        let mut rows: Vec<Vec<&mut [u8]>> =
            (0..STRIPS).map(|_| Vec::with_capacity(HEIGHT)).collect();
        for row in rgb.chunks_exact_mut(WIDTH * 3) {
            for (strip_rows, piece) in rows.iter_mut().zip(row.chunks_exact_mut(STRIP_WIDTH * 3)) {
                strip_rows.push(piece);
            }
        }
        let jobs: Vec<_> = self.strips.iter_mut().zip(rows).enumerate().collect();
        let queue = std::sync::Mutex::new(jobs);
        let textures = &self.textures;
        let work = || {
            loop {
                let job = queue.lock().expect("a render thread panicked").pop();
                let Some((i, (strip, out))) = job else { break };
                let cols = i * STRIP_WIDTH..(i + 1) * STRIP_WIDTH;
                paint_strip(textures, track, &view, spec, &visible, cols, strip, out);
            }
        };
        // One core (`--threads 1`, or a sweep's share) renders on this thread alone.
        if crate::threads::cores() < 2 {
            work();
            return;
        }
        // The helper is a thread of rayon's pool, started once, not one per frame.
        rayon::in_place_scope(|scope| {
            scope.spawn(|_| work());
            work();
        });
    }

    /// Renders one camera, optionally JPEG-encoding it.
    pub fn render(&mut self, track: &Track, pose: Pose, id: CameraId, jpeg: bool) -> CameraImage {
        let mut rgb = vec![0u8; WIDTH * HEIGHT * 3];
        self.render_into(track, pose, &CameraSpec::dashboard(id), &mut rgb);
        let jpeg = jpeg.then(|| encode_jpeg(&rgb, WIDTH as u32, HEIGHT as u32));
        CameraImage { width: WIDTH as u32, height: HEIGHT as u32, rgb: rgb.into(), jpeg }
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
    let mut out = Vec::with_capacity(16 * 1024);
    let encoder = jpeg_encoder::Encoder::new(&mut out, JPEG_QUALITY);
    let w = u16::try_from(width).expect("camera images are far below 65536 pixels wide");
    let h = u16::try_from(height).expect("camera images are far below 65536 pixels high");
    encoder
        .encode(rgb, w, h, jpeg_encoder::ColorType::Rgb)
        .expect("encoding a well-formed RGB buffer into memory cannot fail");
    out.into()
}

/// Camera geometry for one frame: position, basis and the per-row ray parameters.
#[derive(Debug, Clone, Copy)]
struct View {
    /// Camera position on the ground plane.
    x: f32,
    y: f32,
    height: f32,
    /// Ground-plane forward and right unit vectors.
    fwd: [f32; 2],
    right: [f32; 2],
    sin_p: f32,
    cos_p: f32,
    focal: f32,
    cx: f32,
    cy: f32,
    heading: f32,
}

impl View {
    fn new(pose: Pose, spec: &CameraSpec) -> Self {
        let (sh, ch) = pose.heading.sin_cos();
        let fwd = [ch, sh];
        let right = [sh, -ch];
        let x = pose.x + fwd[0] * spec.forward_m + right[0] * spec.right_m;
        let y = pose.y + fwd[1] * spec.forward_m + right[1] * spec.right_m;
        let (sin_p, cos_p) = spec.pitch_deg.to_radians().sin_cos();
        Self {
            x: x as f32,
            y: y as f32,
            height: spec.height_m as f32,
            fwd: [fwd[0] as f32, fwd[1] as f32],
            right: [right[0] as f32, right[1] as f32],
            sin_p: sin_p as f32,
            cos_p: cos_p as f32,
            focal: spec.focal_px as f32,
            cx: WIDTH as f32 / 2.0,
            cy: HEIGHT as f32 / 2.0,
            heading: pose.heading as f32,
        }
    }

    /// Normalised row coordinate of image row edge or centre `v`.
    fn b(&self, v: f32) -> f32 {
        (v - self.cy) / self.focal
    }

    /// Normalised column coordinate.
    fn a(&self, u: f32) -> f32 {
        (u - self.cx) / self.focal
    }

    /// How fast a ray of row `b` descends per unit of its forward ground distance; positive
    /// below the horizon.
    fn descent(&self, b: f32) -> f32 {
        self.sin_p + b * self.cos_p
    }

    /// Forward ground distance where a ray of row `b` meets the ground (below the horizon).
    fn ground_z(&self, b: f32) -> f32 {
        self.height * (self.cos_p - b * self.sin_p) / self.descent(b)
    }

    /// Image row of the horizon.
    fn horizon_row(&self) -> f32 {
        self.cy - self.focal * self.sin_p / self.cos_p
    }

    /// Projects a world point at height `z` to image `(u, v)` and its depth along the axis.
    fn project(&self, wx: f32, wy: f32, z: f32) -> Option<(f32, f32, f32)> {
        let dx = wx - self.x;
        let dy = wy - self.y;
        let ahead = dx * self.fwd[0] + dy * self.fwd[1];
        let side = dx * self.right[0] + dy * self.right[1];
        let up = z - self.height;
        let depth = ahead * self.cos_p - up * self.sin_p;
        if depth < 0.5 {
            return None;
        }
        let cam_up = ahead * self.sin_p + up * self.cos_p;
        Some((self.cx + self.focal * side / depth, self.cy - self.focal * cam_up / depth, depth))
    }
}

fn lerp3(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t]
}

/// `floor` without a libm call (baseline x86-64 has no rounding instruction); exact for the
/// magnitudes a frame sees.
#[inline]
fn fast_floor(x: f32) -> f32 {
    let i = x as i32 as f32;
    if i > x { i - 1.0 } else { i }
}

/// Fraction of `[lo, hi]` covered by `[a, b]`; a point sample when the interval is degenerate.
#[inline]
fn coverage(a: f32, b: f32, lo: f32, hi: f32) -> f32 {
    let width = hi - lo;
    if width < 1e-4 {
        let mid = 0.5 * (lo + hi);
        return if mid >= a && mid <= b { 1.0 } else { 0.0 };
    }
    ((b.min(hi) - a.max(lo)) / width).clamp(0.0, 1.0)
}

/// Fraction of `[lo, hi]` covered by a square wave that is on for `[0, duty)` of every `period`.
#[inline]
fn periodic_coverage(period: f32, duty: f32, lo: f32, hi: f32) -> f32 {
    let integral = |x: f32| {
        let k = fast_floor(x / period);
        k * duty + (x - k * period).min(duty)
    };
    let width = hi - lo;
    if width < 1e-4 {
        return if (lo.rem_euclid(period)) < duty { 1.0 } else { 0.0 };
    }
    ((integral(hi) - integral(lo)) / width).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests;
