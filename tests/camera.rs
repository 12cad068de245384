//! The cameras: real JPEGs of the Udacity size, the road in the reference crop, lane lines to
//! the horizon, and a far field that does not shimmer when the car moves a little.

use pitwall::sim::camera::{CameraId, CameraSpec, HEIGHT, Pose, Renderer, WIDTH};
use pitwall::sim::simulator::{CameraRequest, SimConfig, Simulator};
use pitwall::sim::track::{Track, TrackPoint};

fn render(track: &Track, s: f64, d: f64, id: CameraId) -> Vec<u8> {
    let p = track.line.world(TrackPoint { s, d });
    let pose = Pose { x: p[0], y: p[1], heading: track.line.heading_at(s) };
    let mut rgb = vec![0u8; WIDTH * HEIGHT * 3];
    Renderer::new().render_into(track, pose, &CameraSpec::dashboard(id), &mut rgb);
    rgb
}

fn px(rgb: &[u8], u: usize, v: usize) -> [u8; 3] {
    let i = (v * WIDTH + u) * 3;
    [rgb[i], rgb[i + 1], rgb[i + 2]]
}

fn is_grey(c: [u8; 3]) -> bool {
    let (lo, hi) = (*c.iter().min().unwrap(), *c.iter().max().unwrap());
    hi - lo < 20 && (60..170).contains(&hi)
}

#[test]
fn frames_carry_three_decodable_320x160_jpegs() {
    let track = Track::builtin("lake").unwrap();
    let mut sim = Simulator::new(track, SimConfig::default());
    let frame = sim.frame(&mut Renderer::new(), CameraRequest::ALL_JPEG);
    for cam in [&frame.cameras.center, &frame.cameras.left, &frame.cameras.right] {
        let cam = cam.as_ref().expect("all three rendered");
        let jpeg = cam.jpeg.as_ref().expect("encoded");
        assert_eq!(&jpeg[..2], &[0xFF, 0xD8], "JPEG start of image");
        let decoded = image::load_from_memory_with_format(jpeg, image::ImageFormat::Jpeg).unwrap();
        assert_eq!((decoded.width(), decoded.height()), (320, 160));
        assert_eq!(cam.rgb.len(), 320 * 160 * 3);
    }
    assert!(frame.truth.is_some());
}

#[test]
fn the_reference_crop_holds_the_road_ahead_and_the_sky_is_above() {
    let track = Track::builtin("speedway").unwrap();
    let rgb = render(&track, 100.0, -3.5, CameraId::Center);
    // Rows 60..135 are what the network sees: the road must fill the middle of them.
    let grey = (70..135).filter(|&v| is_grey(px(&rgb, 160, v))).count();
    assert!(grey > 50, "road pixels in the crop's centre column: {grey}");
    let top = px(&rgb, 160, 5);
    assert!(top[2] > top[0] + 40, "blue sky at the top: {top:?}");
}

#[test]
fn the_side_cameras_see_the_road_shifted() {
    let track = Track::builtin("technical").unwrap();
    let left = render(&track, 50.0, 0.0, CameraId::Left);
    let right = render(&track, 50.0, 0.0, CameraId::Right);
    // The center line (bright dashes and their blend) sits right of centre in the left camera.
    let brightest = |rgb: &[u8], v: usize| {
        (0..WIDTH)
            .max_by_key(|&u| px(rgb, u, v).iter().map(|&c| u32::from(c)).sum::<u32>())
            .unwrap()
    };
    let rows: Vec<usize> = (110..130).collect();
    let l: f64 = rows.iter().map(|&v| brightest(&left, v) as f64).sum::<f64>() / rows.len() as f64;
    let r: f64 = rows.iter().map(|&v| brightest(&right, v) as f64).sum::<f64>() / rows.len() as f64;
    assert_ne!(left, right);
    assert!(l > r, "left camera sees the road further right: {l} vs {r}");
}

#[test]
fn lane_lines_reach_the_horizon() {
    let track = Track::builtin("speedway").unwrap();
    let rgb = render(&track, 50.0, 0.0, CameraId::Center);
    // On the straight, each row from just below the horizon (row 57) down to where the edge
    // lines leave the field of view (row 85, 7 m ahead) has a visibly brighter stripe (the
    // solid edge lines) than the asphalt in the middle of a lane.
    for v in 59..85 {
        let lum = |u: usize| px(&rgb, u, v).iter().map(|&c| f64::from(c)).sum::<f64>() / 3.0;
        let lane = lum(160 + (v - 56) / 2);
        let peak = (0..WIDTH).map(lum).fold(0.0, f64::max);
        assert!(peak > lane + 8.0, "row {v}: peak {peak} vs asphalt {lane}");
    }
}

#[test]
fn the_far_field_does_not_shimmer_when_the_car_creeps_forward() {
    let track = Track::builtin("technical").unwrap();
    // Ten frames 3 cm apart: any aliasing of distant lines or texture flips pixels on and off.
    let frames: Vec<Vec<u8>> = (0..10)
        .map(|i| render(&track, 200.0 + f64::from(i) * 0.03, -2.5, CameraId::Center))
        .collect();
    let mut worst: f64 = 0.0;
    for pair in frames.windows(2) {
        let mut sum = 0.0;
        let mut n = 0.0;
        for v in 57..80 {
            for u in 0..WIDTH {
                let (a, b) = (px(&pair[0], u, v), px(&pair[1], u, v));
                sum += a.iter().zip(b).map(|(x, y)| f64::from(x.abs_diff(y))).sum::<f64>() / 3.0;
                n += 1.0;
            }
        }
        worst = worst.max(sum / n);
    }
    assert!(worst < 2.0, "mean change per far pixel {worst} levels for 3 cm of motion");
}
