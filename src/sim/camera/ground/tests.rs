//! The ground row's vector passes against its scalar passes, bit for bit.

use super::super::ground_map::GroundSample;
use super::super::light::Look;
use super::super::texture::NoiseTexture;
use super::surface::{self, Planes, RowPaint, TexAt};
use super::{Corner, CornerRow, Scratch, paint_ground_row};
use crate::sim::rng::SplitMix64;
use crate::sim::track::Track;
use crate::sim::world::World;

/// 43 pixels: five groups of eight and a tail the scalar passes take.
const PIXELS: usize = 43;

/// A random row of corners around `d` values that keep to one surface for runs of pixels, with
/// the odd corner off the field, not a number, or across the lap's end.
fn corners(rng: &mut SplitMix64, track: &Track, lap: f32) -> [CornerRow; 2] {
    let reach = (track.width / 2.0 + track.runoff + 3.0) as f32;
    let mut rows = [CornerRow::default(), CornerRow::default()];
    let mut centre = 0.0f32;
    let mut s = rng.next_f64() as f32 * lap;
    for row in &mut rows {
        row.resize(PIXELS + 1);
    }
    for j in 0..=PIXELS {
        if rng.next_f64() < 0.15 {
            centre = (rng.next_f64() as f32 * 2.0 - 1.0) * reach;
        }
        s = (s + 0.05).rem_euclid(lap);
        for row in &mut rows {
            let jitter = (rng.next_f64() as f32 - 0.5) * 0.1;
            let roll = rng.next_f64();
            let d = if roll < 0.01 { f32::NAN } else { centre + jitter };
            let s = if roll > 0.995 { (s + lap - 0.01).rem_euclid(lap) } else { s };
            row.set(j, Corner { s, d, valid: rng.next_f64() > 0.04 });
        }
    }
    rows
}

fn ground(rng: &mut SplitMix64) -> GroundSample {
    let mut next = || rng.next_f64() as f32;
    let paint = if next() < 0.5 { 1.0 } else { next() };
    let puddle = if next() < 0.5 { 0.0 } else { next() };
    GroundSample { shadow: next(), tone: (next() - 0.5) * 0.3, paint, puddle }
}

fn assert_passes_agree(track: &Track, world: &str, rows: usize) {
    if std::env::var_os("CI").is_some() {
        // Else this would compare the scalar passes with themselves.
        assert!(std::arch::is_x86_feature_detected!("avx2"), "CI runs on CPUs with AVX2");
    }
    let world = World::from_toml(world, "t").unwrap();
    let look = Look::new(track, &world.look(0));
    let (asphalt, grass) = (NoiseTexture::new(0xA5F, 0.04, 6), NoiseTexture::new(0x6A55, 0.08, 6));
    let lap = track.field().lap_length();
    let mut rng = SplitMix64::new(0x5EED_0F61_2000);
    for case in 0..rows {
        let footprint = (rng.next_f64() * 3.0).powi(3) as f32;
        let (asphalt, grass) = (asphalt.level(footprint), grass.level(footprint));
        let (x, y) = (rng.range(-500.0, 500.0) as f32, rng.range(-500.0, 500.0) as f32);
        let (dx, dy) = (rng.range(-0.5, 0.5) as f32, rng.range(-0.5, 0.5) as f32);
        let paint = RowPaint {
            at: TexAt { asphalt: asphalt.position(x, y), grass: grass.position(x, y) },
            step: TexAt { asphalt: asphalt.step(dx, dy), grass: grass.step(dx, dy) },
            asphalt,
            grass,
            track,
            lap,
            look: &look,
            fog: rng.next_f64() as f32,
        };
        let [top, bottom] = corners(&mut rng, track, lap);
        let samples: Vec<GroundSample> = (0..PIXELS).map(|_| ground(&mut rng)).collect();
        let shadow: Vec<f32> = (0..PIXELS).map(|_| rng.next_f64() as f32).collect();

        let mut want_surfaces = Planes::default();
        want_surfaces.resize(PIXELS);
        surface::surfaces_portable(&paint, &top, &bottom, &samples, 0, &mut want_surfaces);
        let mut want = vec![[0f32; 3]; PIXELS];
        surface::light_portable(&paint, &want_surfaces, &shadow, &samples, 0, &mut want);

        let mut scratch = Scratch { top, bottom, ground: samples, shadow, ..Scratch::default() };
        let mut got = vec![[0f32; 3]; PIXELS];
        paint_ground_row(&paint, &mut scratch, &mut got);
        let bits = |v: &[[f32; 3]]| v.iter().map(|c| c.map(f32::to_bits)).collect::<Vec<_>>();
        for u in 0..PIXELS {
            assert_eq!(
                scratch.surfaces.get(u).map(f32::to_bits),
                want_surfaces.get(u).map(f32::to_bits),
                "row {case}, pixel {u}: surface"
            );
        }
        assert_eq!(bits(&got), bits(&want), "row {case}: lit");
    }
}

#[test]
fn the_vector_passes_paint_the_scalar_passes_pixels() {
    let realistic = "light = \"sun\"\nshadows = 1\nsurface_wear = 1\nline_wear = 0.7\n\
                     verge_variety = 1\nrain = 0.8\nseed = 3\n";
    for name in Track::builtin_names() {
        let track = Track::builtin(name).unwrap();
        assert_passes_agree(&track, realistic, 400);
        assert_passes_agree(&track, "", 100);
    }
    // Three lanes: two dividers to keep clear of.
    let mut wide = (*Track::builtin("speedway").unwrap()).clone();
    wide.lanes = 3;
    assert_passes_agree(&wide, "light = \"sun\"\nshadows = 0.5\nseed = 9\n", 200);
}
