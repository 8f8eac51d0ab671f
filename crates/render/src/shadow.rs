//! `GroundShadows`: a lazily filled shadow map of the ground plane for the sun direction.
//!
//! The scene is static between builds, so whether a ground point sees the sun depends only on
//! the point. The map stores, per texel of a regular grid over the scene's extent, whether a
//! shadow ray from the texel centre reaches the sky; texels are traced the first time a frame
//! needs them and kept until the scene is rebuilt (told apart by its generation id) or the
//! detail level changes. Lookups interpolate the four nearest texels bilinearly, which gives
//! shadows slightly soft edges. Points outside the map trace their own shadow ray.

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

    /// Fraction of sunlight reaching ground point (x, y) (0 shadowed, 1 lit), from shadow rays
    /// starting `bias` above the plane. Call [`GroundShadows::prepare`] for the scene first.
    #[inline]
    pub(crate) fn light(&mut self, scene: &Scene, x: f32, y: f32, bias: f32) -> f32 {
        let z = self.ground_z;
        let [nx, ny] = self.size;
        let fx = (x - self.origin[0]) * self.inv_texel - 0.5;
        let fy = (y - self.origin[1]) * self.inv_texel - 0.5;
        let (ix, iy) = (floor_i32(fx), floor_i32(fy));
        if ix < 0 || iy < 0 || ix + 1 >= nx as i32 || iy + 1 >= ny as i32 {
            let p = V3::new(x, y, z + bias);
            let hit = scene.trace(p, scene.sun(), f32::INFINITY, self.detail, true);
            return if hit.is_some() { 0.0 } else { 1.0 };
        }
        let (tx, ty) = (fx - ix as f32, fy - iy as f32);
        let (ix, iy) = (ix as usize, iy as usize);
        let k = iy * nx + ix;
        let mut v = [0.0f32; 4];
        for (n, kk) in [k, k + 1, k + nx, k + nx + 1].into_iter().enumerate() {
            let mut s = self.state[kk];
            if s == UNKNOWN {
                let (cx, cy) = (kk % nx, kk / nx);
                let p = V3::new(
                    self.origin[0] + (cx as f32 + 0.5) * self.texel,
                    self.origin[1] + (cy as f32 + 0.5) * self.texel,
                    z + bias,
                );
                let hit = scene.trace(p, scene.sun(), f32::INFINITY, self.detail, true);
                s = if hit.is_some() { DARK } else { LIT };
                self.state[kk] = s;
            }
            v[n] = if s == LIT { 1.0 } else { 0.0 };
        }
        let top = v[0] + (v[1] - v[0]) * tx;
        let bottom = v[2] + (v[3] - v[2]) * tx;
        top + (bottom - top) * ty
    }
}
