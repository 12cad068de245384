//! Beside the road, procedural and seeded: the kerbs' wear (rubber where cars cut the apex,
//! paint worn off) and the verge's variety (mowing stripes along the lap, dry and bare patches,
//! the ruts of cars that ran wide at a turn's exit). Baked into the ground map with the road's
//! wear, in the same two channels: the tone added to the surface's brightness, and how much of
//! its own colour is left (red and white on a kerb, green on the grass).

use super::wear::noise2;
use crate::sim::rng::SplitMix64;
use crate::sim::track::Track;
use crate::sim::world::WorldLook;

/// The ruts of one car that left the track: from the kerb at `s0`, drifting outwards.
#[derive(Debug, Clone, Copy)]
struct Ruts {
    s0: f32,
    length: f32,
    /// Which side of the road: 1 left, -1 right.
    side: f32,
    /// Metres outwards per metre along.
    drift: f32,
}

/// The kerbs and verge of one track and look.
pub(super) struct Verge {
    seed: u64,
    kerb_wear: f32,
    variety: f32,
    /// From the road's edge to the kerb's outer edge, metres.
    kerb_width: f32,
    /// Per metre of lap: how much of a turn's apex is here (0 to 1), signed by the side of the
    /// road that is inside the turn (positive: left).
    apex: Vec<f32>,
    ruts: Vec<Ruts>,
}

impl Verge {
    pub(super) fn new(track: &Track, look: &WorldLook) -> Self {
        let w = &look.world;
        let lap = track.length() as f32;
        let apex = if w.surface_wear > 0.0 {
            let mut apex = vec![0f32; lap.ceil().max(1.0) as usize];
            let last = apex.len() - 1;
            for turn in track.turns() {
                let span = (turn.to - turn.from).rem_euclid(f64::from(lap)) as f32;
                for k in 0..span.ceil() as usize {
                    let s = (turn.from as f32 + k as f32).rem_euclid(lap);
                    let side = track.line.curvature_at(f64::from(s)).signum() as f32;
                    let bell = (std::f32::consts::PI * k as f32 / span.max(1.0)).sin();
                    apex[(s as usize).min(last)] = side * bell;
                }
            }
            apex
        } else {
            vec![0.0]
        };
        let mut rng = SplitMix64::new(look.layout_seed ^ 0x7E26_E0B5);
        let mut ruts = Vec::new();
        if w.verge_variety > 0.0 {
            for turn in track.turns() {
                if rng.next_f64() >= 0.35 + 0.5 * w.verge_variety {
                    continue;
                }
                let outside = -track.line.curvature_at(turn.to - 5.0).signum() as f32;
                ruts.push(Ruts {
                    s0: (turn.to as f32 - rng.range(10.0, 30.0) as f32).rem_euclid(lap),
                    length: rng.range(15.0, 45.0) as f32,
                    side: outside,
                    drift: rng.range(0.03, 0.12) as f32,
                });
            }
        }
        Self {
            seed: look.layout_seed,
            kerb_wear: w.surface_wear as f32,
            variety: w.verge_variety as f32,
            kerb_width: track.curb_width as f32,
            apex,
            ruts,
        }
    }

    /// Tone and colour left at `(s, d)`, `beyond` metres past the road's edge.
    pub(super) fn at(&self, lap: f32, s: f32, d: f32, beyond: f32) -> (f32, f32) {
        if beyond < self.kerb_width {
            self.kerb(s, d, beyond)
        } else {
            self.grass(lap, s, d, beyond - self.kerb_width)
        }
    }

    /// A kerb: rubbered where cars put their inside wheels over it at an apex, its paint worn
    /// most there and towards the road.
    fn kerb(&self, s: f32, d: f32, beyond: f32) -> (f32, f32) {
        if self.kerb_wear <= 0.0 {
            return (0.0, 1.0);
        }
        let apex = self.apex[(s.max(0.0) as usize).min(self.apex.len() - 1)];
        let inside = if apex * d > 0.0 { apex.abs() } else { 0.25 * apex.abs() };
        let across = 1.0 - 0.6 * beyond / self.kerb_width.max(0.1);
        let streaks = 0.6 + 0.4 * noise2(self.seed ^ 0x4B, s / 2.5, d / 0.4);
        let rubber = self.kerb_wear * inside * across * streaks;
        let faded =
            self.kerb_wear * (0.2 + 0.4 * inside + 0.15 * noise2(self.seed ^ 0x4C, s / 7.0, 0.0));
        (-0.14 * rubber, (1.0 - faded).clamp(0.0, 1.0))
    }

    /// The grass `out` metres past the kerb.
    fn grass(&self, lap: f32, s: f32, d: f32, out: f32) -> (f32, f32) {
        if self.variety <= 0.0 {
            return (0.0, 1.0);
        }
        // Mowing stripes, 3 m wide along the lap, their edges a little soft.
        let stripe = ((std::f32::consts::PI * out / 3.0).sin() * 4.0).clamp(-1.0, 1.0);
        let tone = 0.035 * self.variety * stripe;
        // Dry and bare patches, larger along the lap than across it.
        let n = 0.5 + 0.5 * noise2(self.seed ^ 0xD7, s / 14.0, d / 6.0);
        let mut bare = 0.8 * ((n - (1.0 - 0.45 * self.variety)) / 0.12).clamp(0.0, 1.0);
        for r in &self.ruts {
            let along = (s - r.s0).rem_euclid(lap);
            if along < r.length && r.side * d > 0.0 {
                let centre = r.drift * along;
                let fade = 1.0 - along / r.length;
                for wheel in [centre, centre + 1.6] {
                    let x = (out - wheel) / 0.3;
                    bare = bare.max(0.7 * fade * (1.0 - x * x).max(0.0));
                }
            }
        }
        (tone, 1.0 - bare)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::world::World;

    fn verge(track: &Track, fields: &str) -> Verge {
        let world = World::from_toml(&format!("seed = 5\n{fields}"), "t").unwrap();
        Verge::new(track, &world.look(0))
    }

    #[test]
    fn mowing_stripes_run_along_the_lap_three_metres_wide() {
        let track = Track::builtin("speedway").unwrap();
        let v = verge(&track, "verge_variety = 1\n");
        let lap = track.length() as f32;
        let tone = |s: f32, out: f32| v.grass(lap, s, 9.0 + out, out).0;
        assert!(tone(100.0, 1.5) > 0.03 && tone(100.0, 4.5) < -0.03);
        // Along the lap a stripe keeps its tone; across it, it turns every 3 m.
        for s in [0.0, 250.0, 1300.0] {
            assert_eq!(tone(s, 1.5), tone(100.0, 1.5));
            assert_eq!(tone(s, 7.5), tone(100.0, 1.5));
        }
        let bare = (0..2000).filter(|&i| v.grass(lap, i as f32, 12.0, 4.0).1 < 0.6).count();
        assert!(bare > 100 && bare < 1900, "{bare} of 2000 points bare");
    }

    #[test]
    fn a_lawn_without_variety_and_kerbs_without_wear_are_as_painted() {
        let track = Track::builtin("technical").unwrap();
        let v = verge(&track, "light = \"sun\"\nshadows = 1\n");
        let lap = track.length() as f32;
        for i in 0..500 {
            let s = i as f32 * 7.3;
            assert_eq!(v.at(lap, s, 7.0, 0.4), (0.0, 1.0));
            assert_eq!(v.at(lap, s, -9.0, 3.0), (0.0, 1.0));
        }
    }

    #[test]
    fn kerbs_are_rubbered_on_the_inside_of_a_turn_at_its_apex() {
        let track = Track::builtin("technical").unwrap();
        let v = verge(&track, "surface_wear = 1\n");
        let turn = track.turns()[0];
        let span = (turn.to - turn.from).rem_euclid(track.length());
        let apex = (turn.from + span / 2.0).rem_euclid(track.length());
        let inside = track.line.curvature_at(apex).signum() as f32;
        let hw = (track.width / 2.0) as f32;
        let tone = |side: f32| v.kerb(apex as f32, side * (hw + 0.3), 0.3).0;
        assert!(
            tone(inside) < 2.0 * tone(-inside) && tone(inside) < -0.05,
            "{} {}",
            tone(inside),
            tone(-inside)
        );
        // Paint wears everywhere a little, most at the apex.
        let straight = (turn.from - 30.0).rem_euclid(track.length()) as f32;
        assert!(
            v.kerb(apex as f32, inside * (hw + 0.3), 0.3).1 < v.kerb(straight, hw + 0.3, 0.3).1
        );
    }
}
