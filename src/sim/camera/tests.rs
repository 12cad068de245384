//! The renderer's own checks.

use super::*;

#[test]
fn coverage_is_the_overlap_fraction() {
    assert!((coverage(0.0, 1.0, 0.5, 1.5) - 0.5).abs() < 1e-6);
    assert_eq!(coverage(0.0, 1.0, 2.0, 3.0), 0.0);
    assert_eq!(coverage(0.0, 1.0, 0.5, 0.5), 1.0);
    assert!((periodic_coverage(9.0, 3.0, 0.0, 90.0) - 1.0 / 3.0).abs() < 1e-5);
    assert!((periodic_coverage(9.0, 3.0, 1.0, 2.0) - 1.0).abs() < 1e-6);
    assert_eq!(periodic_coverage(9.0, 3.0, 4.0, 8.0), 0.0);
}

#[test]
fn projection_and_ground_rays_agree() {
    let view =
        View::new(Pose { x: 10.0, y: 5.0, heading: 0.3 }, &CameraSpec::dashboard(CameraId::Center));
    for row in [70.0f32, 100.0, 150.0] {
        let b = view.b(row);
        let z = view.ground_z(b);
        let wx = view.x + view.fwd[0] * z;
        let wy = view.y + view.fwd[1] * z;
        let (u, v, _) = view.project(wx, wy, 0.0).expect("in front");
        assert!((u - view.cx).abs() < 1e-3 && (v - row).abs() < 1e-2, "row {row}: {u} {v}");
        let back = view.b_at_ground_z(z);
        assert!((back - b).abs() < 1e-5, "row {row}: b {b}, back from {z} m: {back}");
    }
    assert!(view.horizon_row() > 50.0 && view.horizon_row() < 60.0, "{}", view.horizon_row());
}

#[test]
fn a_channel_becomes_the_byte_of_the_saturating_cast() {
    let cast = |x: f32| ((x * 255.0 + 0.5) as i32).clamp(0, 255) as u8;
    // Every 4099th bit pattern (signs, NaNs, infinities, subnormals), and each byte's edges:
    // a few spacings either side of k/255 and of (k + 0.5)/255, where rounding decides.
    let strided = (0..=u32::MAX).step_by(4099).map(f32::from_bits);
    let edges = (0..=256).flat_map(|k| {
        [k as f32 / 255.0, (k as f32 + 0.5) / 255.0, (k as f32 - 0.5) / 255.0].into_iter().flat_map(
            |x| (-8i32..=8).map(move |step| f32::from_bits(x.to_bits().wrapping_add_signed(step))),
        )
    });
    let specials = [f32::NAN, -f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 0.0, -0.0, 1.0, 1e30];
    let mut checked = 0;
    for x in strided.chain(edges).chain(specials) {
        assert_eq!(channel_byte(x), cast(x), "{x:e} ({:#010x})", x.to_bits());
        checked += 1;
    }
    assert!(checked > 1_000_000, "{checked}");
}

#[test]
fn the_hood_covers_what_lay_under_it_entirely() {
    use crate::sim::rng::SplitMix64;
    let track = crate::sim::track::Track::builtin("speedway").unwrap();
    let world = crate::sim::world::World::from_toml("light = \"sun\"\nseed = 1\n", "t").unwrap();
    let look = light::Look::new(&track, &world.look(0));
    let mut rng = SplitMix64::new(0x400D);
    for id in CameraId::ALL {
        let spec = CameraSpec::dashboard(id);
        for strip in 0..STRIPS {
            let cols = strip * STRIP_WIDTH..(strip + 1) * STRIP_WIDTH;
            let hood_row = scene::hood_full_row(&spec, cols.clone());
            // Two different pasts under the hood: what it covers wholly must not show.
            let covered = [0, 1].map(|_| {
                let mut pixels: Vec<[f32; 3]> = (0..STRIP_WIDTH * HEIGHT)
                    .map(|_| std::array::from_fn(|_| rng.next_f64() as f32))
                    .collect();
                let mut band = Band { cols: cols.clone(), hood_row, pixels: &mut pixels };
                scene::draw_hood(&spec, &look, &mut band);
                pixels[hood_row * STRIP_WIDTH..]
                    .iter()
                    .map(|p| p.map(f32::to_bits))
                    .collect::<Vec<_>>()
            });
            assert!(hood_row < HEIGHT && !covered[0].is_empty());
            assert_eq!(covered[0], covered[1], "{id:?}, strip {strip}: rows from {hood_row}");
        }
    }
}

#[test]
fn a_frame_does_not_depend_on_the_frames_rendered_before_it() {
    use crate::sim::track::{Track, TrackPoint};
    use crate::sim::world::{World, WorldPreset};
    let mut differing = Vec::new();
    for preset in [WorldPreset::Realistic, WorldPreset::Hard] {
        let world = World::preset(preset).seeded(|| 9);
        for name in Track::builtin_names() {
            let track = Track::builtin(name).unwrap().in_world(world.clone());
            let pose_at = |fraction: f64, d: f64| {
                let s = fraction * track.length();
                let p = track.line.world(TrackPoint { s, d });
                Pose { x: p[0], y: p[1], heading: track.line.heading_at(s) }
            };
            // Drawn in a turn at speed, so the body pitches and rolls and the ground smears.
            let moment = Moment { t_s: 3.0, speed_mps: 25.0, lap: 0, lateral_mps2: 3.0 };
            let (seen, before) = (pose_at(0.3, 1.0), pose_at(0.7, -4.0));
            for id in CameraId::ALL {
                let fresh = Renderer::new().render_at(&track, seen, moment, id, false).rgb;
                let mut used = Renderer::new();
                let past = Moment { t_s: 11.0, speed_mps: 5.0, lap: 0, lateral_mps2: -2.0 };
                let _ = used.render_at(&track, before, past, id, false);
                let after = used.render_at(&track, seen, moment, id, false).rgb;
                assert_eq!(fresh.len(), WIDTH * HEIGHT * 3);
                if fresh != after {
                    let at = fresh.iter().zip(after.iter()).position(|(a, b)| a != b).unwrap();
                    let (v, u) = (at / 3 / WIDTH, at / 3 % WIDTH);
                    differing.push(format!("{preset:?} {name} {id:?}: row {v}, column {u}"));
                }
            }
        }
    }
    assert!(differing.is_empty(), "frames that depend on their past: {differing:#?}");
}
