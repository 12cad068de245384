//! The frame's motion, measured on whole renders: the body rolls outwards in a turn (the
//! horizon tilts the way a rolled camera sees it, by the angle asked for) while the hood holds
//! still, and motion blur smears the near ground more than the far, grows with speed and leaves
//! the sky sharp.

use pitwall::sim::camera::{CameraId, HEIGHT, Moment, Pose, Renderer, WIDTH};
use pitwall::sim::track::{Track, TrackPoint};
use pitwall::sim::world::World;

fn render(fields: &str, at: f64, moment: Moment) -> Vec<u8> {
    let world = World::from_toml(&format!("seed = 3\n{fields}"), "test world").unwrap();
    let track = Track::builtin("lake").unwrap().in_world(world);
    let p = track.line.world(TrackPoint { s: at, d: 0.0 });
    let pose = Pose { x: p[0], y: p[1], heading: track.line.heading_at(at) };
    Renderer::new().render_at(&track, pose, moment, CameraId::Center, false).rgb.to_vec()
}

fn px(rgb: &[u8], u: usize, v: usize) -> [f64; 3] {
    let i = (v * WIDTH + u) * 3;
    [f64::from(rgb[i]), f64::from(rgb[i + 1]), f64::from(rgb[i + 2])]
}

/// Per column, how many rows of sky run down from the top (blue well above red).
fn sky_depth(rgb: &[u8]) -> Vec<f64> {
    (0..WIDTH)
        .map(|u| (0..HEIGHT).take_while(|&v| px(rgb, u, v)[2] - px(rgb, u, v)[0] > 38.0).count())
        .map(|n| n as f64)
        .collect()
}

/// The least-squares slope of `y` against the column's distance from the image centre.
fn slope(y: &[f64]) -> f64 {
    let xs: Vec<f64> = (0..y.len()).map(|u| u as f64 + 0.5 - WIDTH as f64 / 2.0).collect();
    let (mx, my) =
        (xs.iter().sum::<f64>() / xs.len() as f64, y.iter().sum::<f64>() / y.len() as f64);
    let cov: f64 = xs.iter().zip(y).map(|(x, y)| (x - mx) * (y - my)).sum();
    let var: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    cov / var
}

#[test]
fn the_body_rolls_outwards_in_a_turn_by_the_angle_asked_for_and_the_hood_holds_still() {
    // 3 degrees a g at half a g, standing still so the road adds nothing: 1.5 degrees.
    let turning = |lateral_mps2: f64| Moment { lateral_mps2, ..Moment::default() };
    let level = render("", 1400.0, Moment::default());
    let flat = sky_depth(&level);
    let tilt = |lateral: f64| {
        let rolled = render("suspension_roll_deg = 3\n", 1400.0, turning(lateral));
        let depth = sky_depth(&rolled);
        let delta: Vec<f64> = depth.iter().zip(&flat).map(|(a, b)| a - b).collect();
        // The hood and the rows just above its edge are the car's: they roll with the camera.
        for v in 151..HEIGHT {
            for u in 0..WIDTH {
                assert_eq!(px(&rolled, u, v), px(&level, u, v), "hood pixel ({u}, {v}) moved");
            }
        }
        slope(&delta)
    };
    let expected = 1.5f64.to_radians().tan();
    // Turning left the body leans right: the camera's right side goes down, so the world (and
    // its horizon) rises on the right of the image, where the sky gets shallower.
    let left = tilt(0.5 * 9.81);
    assert!(
        (left + expected).abs() < 0.35 * expected,
        "left turn: slope {left:.4}, want {:.4}",
        -expected
    );
    let right = tilt(-0.5 * 9.81);
    assert!(
        (right - expected).abs() < 0.35 * expected,
        "right turn: slope {right:.4}, want {expected:.4}"
    );
    assert!(tilt(0.0).abs() < 0.1 * expected, "no cornering, no roll");
}

/// Sum of absolute differences between neighbours (across and down) over rows `rows`.
fn detail(rgb: &[u8], rows: std::ops::Range<usize>) -> f64 {
    let mut sum = 0.0;
    for v in rows {
        for u in 0..WIDTH - 1 {
            let (a, right, down) = (px(rgb, u, v), px(rgb, u + 1, v), px(rgb, u, v + 1));
            for k in 0..3 {
                sum += (a[k] - right[k]).abs() + (a[k] - down[k]).abs();
            }
        }
    }
    sum
}

#[test]
fn motion_blur_smears_the_near_ground_grows_with_speed_and_leaves_the_sky_sharp() {
    let at = |speed_mps: f64| Moment { speed_mps, ..Moment::default() };
    let blur = "shutter_ms = 12\n";
    let still = render(blur, 1400.0, at(0.0));
    let fast = render(blur, 1400.0, at(30.0));
    let faster = render(blur, 1400.0, at(45.0));
    // The horizon is at row 57 (9.5 degrees down, 138.6 px focal): above it nothing moves.
    assert_eq!(still[..50 * WIDTH * 3], fast[..50 * WIDTH * 3], "the sky moved");
    let (near, far) = (110..140, 60..72);
    let lost = |img: &[u8], rows: std::ops::Range<usize>| {
        1.0 - detail(img, rows.clone()) / detail(&still, rows)
    };
    let (near_lost, far_lost) = (lost(&fast, near.clone()), lost(&fast, far));
    assert!(
        near_lost > 0.1,
        "the near ground kept {:.0} % of its detail",
        100.0 * (1.0 - near_lost)
    );
    assert!(near_lost > 2.0 * far_lost.max(0.0), "near lost {near_lost:.3}, far {far_lost:.3}");
    // Where the smear is a few pixels long, more speed takes more (nearer, the lines that run
    // towards the horizon are all that is left, and the flow runs along them).
    let middle = 76..100;
    let (middle_lost, faster_lost) = (lost(&fast, middle.clone()), lost(&faster, middle));
    assert!(
        faster_lost > middle_lost + 0.01,
        "more speed, more blur: {faster_lost:.3} against {middle_lost:.3} lost"
    );
}
