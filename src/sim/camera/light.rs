//! A lap's look turned into what the painters read: sky and haze colours, the fog's distance,
//! the light on flat ground in the sun and in shadow, on walls and on roadside objects, and
//! the baked [`GroundMap`] of shadows and wear.
//!
//! The sun model is a direct beam (dimmed by the air it crosses and by cloud, warmer as the sun
//! gets low) plus the sky's diffuse light, normalised so that flat ground in a clear
//! mid-afternoon sun (50 degrees up) keeps its own colour. Shadows keep the diffuse part only;
//! cloud softens them. `flat` light keeps every surface in its own colour.

use std::sync::Arc;

use super::ground_map::GroundMap;
use super::lerp3;
use crate::sim::track::Track;
use crate::sim::world::{LightModel, World, WorldLook};

/// The plain renderer's colours.
pub(super) const SKY_TOP: [f32; 3] = [0.30, 0.50, 0.82];
pub(super) const SKY_HORIZON: [f32; 3] = [0.72, 0.80, 0.90];
pub(super) const HAZE: [f32; 3] = [0.66, 0.72, 0.76];
pub(super) const HILLS: [f32; 3] = [0.36, 0.47, 0.42];

/// Everything the painters need from the world for one lap.
#[derive(Debug)]
pub(super) struct Look {
    /// Nothing beyond the plain renderer's own look: painters take their exact plain paths.
    pub plain: bool,
    /// The sun lights the scene (else every surface keeps its own colour).
    pub lit_by_sun: bool,
    /// The drawn world.
    pub world: World,
    /// Seeds the lens drops and the sensor noise.
    pub layout_seed: u64,
    pub sky_top: [f32; 3],
    pub sky_horizon: [f32; 3],
    pub haze: [f32; 3],
    pub hills: [f32; 3],
    /// Fog leaves `exp(-z / fog_scale_m)` of a surface's own colour at distance `z`.
    pub fog_scale_m: f32,
    /// Multiplier of a horizontal surface in the sun, and in full shadow.
    pub sunlit: [f32; 3],
    pub shaded: [f32; 3],
    /// How much of the way from `sunlit` to `shaded` a full shadow goes (cloud softens it).
    pub shadow_depth: f32,
    /// Multipliers of a vertical face: the sky's share, and the sun's when it faces the sun.
    pub face_ambient: [f32; 3],
    pub face_direct: [f32; 3],
    /// Horizontal unit vector towards the sun, and the tangent of its elevation.
    pub sun_h: [f32; 2],
    pub tan_elevation: f32,
    /// Unit vector towards the sun (x, y, up).
    pub sun: [f32; 3],
    /// Colour of the sun's glow in the sky (zero when there is none).
    pub glow: [f32; 3],
    /// The road's and the verge's wear, shadows and puddles (none in the plain look).
    pub ground: Option<Arc<GroundMap>>,
}

impl Look {
    /// The look of `look` on `track`.
    pub(super) fn new(track: &Track, look: &WorldLook) -> Self {
        let w = &look.world;
        let plain = w.is_plain();
        let elevation = (w.sun_elevation_deg as f32).to_radians();
        let azimuth = (w.sun_azimuth_deg as f32).to_radians();
        let (se, ce) = elevation.sin_cos();
        let overcast = w.overcast as f32;
        let sun_h = [azimuth.cos(), azimuth.sin()];
        let mut out = Self {
            plain,
            lit_by_sun: w.light == LightModel::Sun,
            world: w.clone(),
            layout_seed: look.layout_seed,
            sky_top: SKY_TOP,
            sky_horizon: SKY_HORIZON,
            haze: HAZE,
            hills: HILLS,
            fog_scale_m: (w.visibility_m / 3.0) as f32,
            sunlit: [1.0; 3],
            shaded: [1.0; 3],
            shadow_depth: 0.0,
            face_ambient: [1.0; 3],
            face_direct: [0.0; 3],
            sun_h,
            tan_elevation: elevation.tan(),
            sun: [sun_h[0] * ce, sun_h[1] * ce, se],
            glow: [0.0; 3],
            ground: None,
        };
        let grey = |v: f32| [v, v, v];
        let scale = |c: [f32; 3], k: f32| [c[0] * k, c[1] * k, c[2] * k];
        if w.light == LightModel::Sun {
            // Warmer and dimmer as the sun nears the horizon: more air in the way.
            let warm = (1.0 - se).powi(2);
            let beam = (1.0 - 0.85 * overcast) * (-0.12 / se.max(0.03)).exp();
            let sky_light = 0.25 + 0.2 * se + 0.15 * overcast;
            let sun_colour = lerp3([1.0, 0.98, 0.95], [1.0, 0.78, 0.55], warm);
            let sky_colour = lerp3([0.92, 0.97, 1.08], [1.0, 1.0, 1.0], overcast);
            let norm = 1.0 / 1.058;
            let ambient = scale(sky_colour, sky_light * norm);
            let direct = scale(sun_colour, beam * norm);
            out.shaded = ambient;
            out.sunlit = [
                ambient[0] + direct[0] * se,
                ambient[1] + direct[1] * se,
                ambient[2] + direct[2] * se,
            ];
            out.shadow_depth = (w.shadows as f32) * (1.0 - 0.8 * overcast);
            out.face_ambient = scale(ambient, 0.9);
            out.face_direct = scale(direct, ce);
            let brightness = (0.55 + 0.45 * se.sqrt()) * (1.0 - 0.3 * overcast);
            out.sky_top = scale(lerp3(SKY_TOP, grey(0.62), overcast), brightness);
            let horizon = lerp3(SKY_HORIZON, [0.95, 0.76, 0.58], 0.5 * warm * (1.0 - overcast));
            out.sky_horizon = scale(lerp3(horizon, grey(0.76), overcast), brightness);
            out.haze = scale(lerp3(HAZE, grey(0.72), overcast), brightness);
            out.hills = scale(HILLS, out.sunlit[1].min(1.2));
            out.glow = scale(sun_colour, 1.0 - overcast);
        }
        let on_the_ground = (w.light == LightModel::Sun && w.shadows > 0.0)
            || w.surface_wear > 0.0
            || w.line_wear > 0.0
            || w.verge_variety > 0.0
            || w.rain > 0.0;
        if on_the_ground {
            out.ground = Some(GroundMap::for_look(track, look));
        }
        out
    }

    /// The light on flat ground with `shadow` (0 to 1) of the sun blocked.
    #[inline]
    pub(super) fn ground_light(&self, shadow: f32) -> [f32; 3] {
        let k = self.shadow_depth * shadow;
        lerp3(self.sunlit, self.shaded, k)
    }

    /// The light on a vertical face whose outward normal is `normal` (horizontal, unit).
    #[inline]
    pub(super) fn face_light(&self, normal: [f32; 2]) -> [f32; 3] {
        let facing = (normal[0] * self.sun_h[0] + normal[1] * self.sun_h[1]).max(0.0);
        [
            self.face_ambient[0] + self.face_direct[0] * facing,
            self.face_ambient[1] + self.face_direct[1] * facing,
            self.face_ambient[2] + self.face_direct[2] * facing,
        ]
    }

    /// The fog's share of a surface's colour at distance `z`, metres.
    #[inline]
    pub(super) fn fog(&self, z: f32) -> f32 {
        1.0 - (-z / self.fog_scale_m).exp()
    }
}

/// Multiplies a colour by a light, channel by channel.
#[inline]
pub(super) fn lit(c: [f32; 3], light: [f32; 3]) -> [f32; 3] {
    [c[0] * light[0], c[1] * light[1], c[2] * light[2]]
}
