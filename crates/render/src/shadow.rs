//! `GroundShadows`: a lazily filled shadow map of the ground plane for the sun direction.
//!
//! The scene is static between builds, so whether a ground point sees the sun depends only on
//! the point. The map stores, per texel of a regular grid over the scene's extent, whether a
//! shadow ray from the texel centre reaches the sky; texels are traced the first time a frame
//! needs them and kept until the scene is rebuilt (told apart by its generation id) or the
//! detail level changes. Near the camera, a point takes the value of the four texels around it
//! when they agree and traces its own shadow ray when they do not (a shadow edge), so edges are
//! as sharp as with a ray per pixel; only shadows thinner than a texel can be missed. Where a
//! pixel covers more than a texel, the nearest texel alone is used, traced for that pixel and not
//! kept (no other pixel would look it up), so a frame traces at most one shadow ray per such
//! pixel. Points outside the map trace their own ray.

use crate::math::{floor_i32, V3};
use crate::scene::Scene;

/// Texel edge in world units.
const TEXEL: f32 = 0.25;
/// Margin around the scene extent covered by the map (shadows fall beyond objects' footprints).
const MARGIN: f32 = 24.0;
/// Most texels per axis (bounds memory: at most 2048² bytes).
const MAX_TEXELS: usize = 2048;

const UNKNOWN: u8 = 0;
const LIT: u8 = 1;
const DARK: u8 = 2;

#[derive(Clone, Debug, Default)]
pub(crate) struct GroundShadows {
    /// Scene generation and detail level the map belongs to (generation 0: none).
    generation: u64,
    detail: u8,
    ground_z: f32,
    origin: [f32; 2],
    inv_texel: f32,
    texel: f32,
    size: [usize; 2],
    state: Vec<u8>,
}

impl GroundShadows {
    /// Makes the map belong to `scene` at `detail`, clearing it if it belonged to another.
    pub(crate) fn prepare(&mut self, scene: &Scene, detail: u8) {
        let g = scene.generation();
        let z = scene.environment.ground_z;
        if g == self.generation && detail == self.detail && z.to_bits() == self.ground_z.to_bits() {
            return;
        }
        self.generation = g;
        self.detail = detail;
        self.ground_z = z;
        self.state.clear();
        self.size = [0, 0];
        let Some((lo, hi)) = scene.extent() else {
            return;
        };
        let (w, h) = (hi[0] - lo[0] + 2.0 * MARGIN, hi[1] - lo[1] + 2.0 * MARGIN);
        let texel = TEXEL.max(w.max(h) / MAX_TEXELS as f32);
        let nx = ((w / texel) as usize + 1).min(MAX_TEXELS);
        let ny = ((h / texel) as usize + 1).min(MAX_TEXELS);
        self.origin = [lo[0] - MARGIN, lo[1] - MARGIN];
        self.texel = texel;
        self.inv_texel = 1.0 / texel;
        self.size = [nx, ny];
        self.state.resize(nx * ny, UNKNOWN);
    }

    /// Sunlight reaching ground point (x, y): 0 shadowed, 1 lit, from shadow rays
    /// starting `bias` above the plane. Call [`GroundShadows::prepare`] for the scene first.
    /// `far`: the pixel covers more than a texel (the nearest texel's shadow ray alone, traced
    /// for this pixel).
    #[inline(always)]
    pub(crate) fn light(&mut self, scene: &Scene, x: f32, y: f32, bias: f32, far: bool) -> f32 {
        let z = self.ground_z;
        let [nx, ny] = self.size;
        let fx = (x - self.origin[0]) * self.inv_texel - 0.5;
        let fy = (y - self.origin[1]) * self.inv_texel - 0.5;
        let (ix, iy) = (floor_i32(fx), floor_i32(fy));
        if ix < 0 || iy < 0 || ix + 1 >= nx as i32 || iy + 1 >= ny as i32 {
            let p = V3::new(x, y, z + bias);
            let blocked = scene.in_shadow(p, self.detail);
            return if blocked { 0.0 } else { 1.0 };
        }
        let (tx, ty) = (fx - ix as f32, fy - iy as f32);
        let (ix, iy) = (ix as usize, iy as usize);
        let k = iy * nx + ix;
        if far {
            // The nearest texel's value, traced afresh rather than kept: such a pixel lies several
            // texels from its neighbours and moves between frames, so the map would hold the
            // texel for no other look-up and cost a load that misses the caches.
            let (kx, ky) = (ix + usize::from(tx >= 0.5), iy + usize::from(ty >= 0.5));
            return if self.traced_lit(scene, kx, ky, bias) {
                1.0
            } else {
                0.0
            };
        }
        // Where the four texels around the point agree, so does the point (up to features
        // thinner than a texel); where they differ, the point is on a shadow edge and traces its
        // own ray, so edges stay as sharp as with a shadow ray per pixel.
        let a = self.texel_lit(scene, k, bias);
        if a == self.texel_lit(scene, k + 1, bias)
            && a == self.texel_lit(scene, k + nx, bias)
            && a == self.texel_lit(scene, k + nx + 1, bias)
        {
            return if a { 1.0 } else { 0.0 };
        }
        let p = V3::new(x, y, z + bias);
        let blocked = scene.in_shadow(p, self.detail);
        if blocked {
            0.0
        } else {
            1.0
        }
    }

    /// Whether texel `k` sees the sun, tracing it on first use.
    #[inline(always)]
    fn texel_lit(&mut self, scene: &Scene, k: usize, bias: f32) -> bool {
        let mut s = self.state[k];
        if s == UNKNOWN {
            let nx = self.size[0];
            s = if self.traced_lit(scene, k % nx, k / nx, bias) {
                LIT
            } else {
                DARK
            };
            self.state[k] = s;
        }
        s == LIT
    }

    /// Whether the shadow ray from the centre of texel (ix, iy) reaches the sky.
    #[inline(always)]
    fn traced_lit(&self, scene: &Scene, ix: usize, iy: usize, bias: f32) -> bool {
        let p = V3::new(
            self.origin[0] + (ix as f32 + 0.5) * self.texel,
            self.origin[1] + (iy as f32 + 0.5) * self.texel,
            self.ground_z + bias,
        );
        !scene.in_shadow(p, self.detail)
    }

    /// Distance beyond which a pixel of angular size `pixel` (radians, about) covers more than a
    /// texel.
    #[inline]
    pub(crate) fn far_distance(&self, pixel: f32) -> f32 {
        if pixel > 0.0 {
            self.texel / pixel
        } else {
            f32::INFINITY
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitive::{Material, Primitive, Shape};
    use crate::scene::Environment;

    fn scene(sun: [f32; 3]) -> Scene {
        let mut s = Scene::new(
            Environment {
                ground_z: -1.0,
                sun_direction: sun,
                ..Environment::default()
            },
            4.0,
        );
        // A roof 4 × 4 m at z ∈ [3, 4] over the origin.
        s.push(Primitive::always(
            Shape::Box {
                min: [-2.0, -2.0, 3.0],
                max: [2.0, 2.0, 4.0],
            },
            Material::plain([0.5; 3]),
        ));
        s.build();
        s
    }

    #[test]
    fn the_map_is_dark_under_an_object_lit_elsewhere_and_sharp_at_the_edge() {
        let s = scene([0.0, 0.0, 1.0]);
        let mut m = GroundShadows::default();
        m.prepare(&s, 2);
        assert_eq!(m.light(&s, 0.0, 0.0, 0.02, false), 0.0);
        assert_eq!(m.light(&s, 0.0, 0.0, 0.02, true), 0.0);
        assert_eq!(m.light(&s, 10.0, 0.0, 0.02, false), 1.0);
        // Texel centres lie at multiples of 0.5 offset by 0.25 from the map origin; at the
        // roof's edge x = 2 the light ramps from 0 to 1 within one texel.
        let edge = m.light(&s, 2.0, 0.0, 0.02, false);
        assert!((0.0..=1.0).contains(&edge));
        let mut prev = 0.0;
        for k in 0..=20 {
            let l = m.light(&s, 1.5 + k as f32 * 0.05, 0.0, 0.02, false);
            assert!(
                l >= prev - 1e-6,
                "light must not decrease leaving the shadow"
            );
            prev = l;
        }
        assert_eq!(prev, 1.0);
        // Outside the map: traced directly.
        assert_eq!(m.light(&s, 5000.0, 0.0, 0.02, false), 1.0);
    }

    #[test]
    fn a_far_pixel_takes_the_shadow_ray_of_its_nearest_texel_centre() {
        // Sun from +x and +y at 45°: the roof's shadow falls diagonally across many texels.
        let s = scene([1.0, 1.0, 1.5]);
        let mut m = GroundShadows::default();
        m.prepare(&s, 2);
        let (mut dark, mut lit) = (0, 0);
        for i in 0..4000u32 {
            let x = (i % 80) as f32 * 0.173 - 9.0;
            let y = (i / 80) as f32 * 0.191 - 8.0;
            let got = m.light(&s, x, y, 0.02, true);
            let centre = |v: f32, o: f32| ((v - o) / m.texel).floor() * m.texel + o + 0.5 * m.texel;
            let p = V3::new(centre(x, m.origin[0]), centre(y, m.origin[1]), -1.0 + 0.02);
            let want = if s.in_shadow(p, 2) { 0.0 } else { 1.0 };
            assert_eq!(got, want, "ground point ({x}, {y})");
            dark += (got == 0.0) as usize;
            lit += (got == 1.0) as usize;
        }
        assert!(dark > 200 && lit > 200, "{dark} dark, {lit} lit");
    }

    #[test]
    fn the_map_follows_the_sun_and_is_cleared_when_the_scene_is_rebuilt() {
        // Sun from +x at 45°: the shadow falls towards −x, around x ∈ [−6.5, −2.5] at z = −1.
        let mut s = scene([1.0, 0.0, 1.0]);
        let mut m = GroundShadows::default();
        m.prepare(&s, 2);
        assert_eq!(m.light(&s, -4.5, 0.0, 0.02, false), 0.0);
        assert_eq!(m.light(&s, 0.0, 0.0, 0.02, false), 1.0);
        // Rebuilt with the roof moved away: the cached shadow must not survive.
        s.clear();
        s.push(Primitive::always(
            Shape::Sphere {
                center: [50.0, 50.0, 0.0],
                radius: 1.0,
            },
            Material::plain([0.5; 3]),
        ));
        s.build();
        m.prepare(&s, 2);
        assert_eq!(m.light(&s, -4.5, 0.0, 0.02, false), 1.0);
    }
}
