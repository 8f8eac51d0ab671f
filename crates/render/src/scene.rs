//! A `Scene`: the environment (sky, ground plane, sun) plus primitives indexed by a uniform 2D
//! grid over the ground plane, traversed per ray with a DDA (Amanatides & Woo 1987).
//!
//! The grid suits scenes that are wide and flat (a plain with trees): a ray visits only the cells
//! its ground projection crosses, and stops at the first cell whose exit lies beyond its nearest
//! hit. A scene is cleared and refilled between episodes without freeing its buffers.

use crate::math::V3;
use crate::primitive::{intersect, Part, Primitive};
use serde::{Deserialize, Serialize};

/// Everything that is not a primitive: sky colours, the infinite ground plane and the sun.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Environment {
    /// Sky colour at the horizon (also the fog colour).
    pub sky_horizon: [f32; 3],
    /// Sky colour straight up.
    pub sky_zenith: [f32; 3],
    /// Height of the ground plane `z = ground_z`.
    pub ground_z: f32,
    /// Two ground colours mixed by procedural noise when textured (their mean when not).
    pub ground_a: [f32; 3],
    pub ground_b: [f32; 3],
    /// Size in world units of the ground texture's coarse features.
    pub ground_texture_scale: f32,
    /// Seed of the ground texture.
    pub texture_seed: u32,
    /// Unit direction towards the sun.
    pub sun_direction: [f32; 3],
}

impl Default for Environment {
    fn default() -> Self {
        Self {
            sky_horizon: [0.78, 0.85, 0.92],
            sky_zenith: [0.35, 0.55, 0.85],
            ground_z: 0.0,
            ground_a: [0.33, 0.47, 0.20],
            ground_b: [0.45, 0.42, 0.24],
            ground_texture_scale: 6.0,
            texture_seed: 0,
            sun_direction: [0.45, 0.30, 0.84],
        }
    }
}

/// The nearest surface a ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub primitive: u32,
    pub part: Part,
}

/// A drawable world: environment + primitives + the acceleration grid.
#[derive(Clone, Debug)]
pub struct Scene {
    pub environment: Environment,
    primitives: Vec<Primitive>,
    /// Requested grid cell edge length in world units.
    cell_size: f32,
    /// Cell edge actually used (larger when the primitives are spread very wide).
    cell: f32,
    // Grid (valid after `build`): origin, cells, CSR lists of primitive indices.
    origin: [f32; 2],
    cells: [usize; 2],
    cell_start: Vec<u32>,
    cell_items: Vec<u32>,
    z_range: (f32, f32),
    built: bool,
}

impl Default for Scene {
    fn default() -> Self {
        Self::new(Environment::default(), 8.0)
    }
}

/// Most cells per axis: bounds memory when primitives are spread far apart.
const MAX_CELLS_PER_AXIS: usize = 512;

impl Scene {
    /// An empty scene. `cell_size` (world units, > 0) sets the grid resolution: about the spacing
    /// of the objects is a good choice.
    pub fn new(environment: Environment, cell_size: f32) -> Self {
        Self {
            environment,
            primitives: Vec::new(),
            cell_size: if cell_size.is_finite() && cell_size > 0.0 {
                cell_size
            } else {
                8.0
            },
            cell: 8.0,
            origin: [0.0; 2],
            cells: [0; 2],
            cell_start: Vec::new(),
            cell_items: Vec::new(),
            z_range: (0.0, 0.0),
            built: false,
        }
    }

    /// Removes all primitives, keeping allocated capacity.
    pub fn clear(&mut self) {
        self.primitives.clear();
        self.built = false;
    }

    /// Adds a primitive; invalid ones (non-finite or degenerate) are dropped. Returns whether it
    /// was added. Call [`Scene::build`] after the last push.
    pub fn push(&mut self, primitive: Primitive) -> bool {
        if primitive.is_valid() {
            self.primitives.push(primitive);
            self.built = false;
            true
        } else {
            false
        }
    }

    pub fn primitives(&self) -> &[Primitive] {
        &self.primitives
    }

    /// (Re)builds the grid over the current primitives, reusing its buffers.
    pub fn build(&mut self) {
        self.cell_start.clear();
        self.cell_items.clear();
        if self.primitives.is_empty() {
            self.cells = [0, 0];
            self.built = true;
            return;
        }
        let mut lo = V3::new(f32::INFINITY, f32::INFINITY, f32::INFINITY);
        let mut hi = V3::new(f32::NEG_INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY);
        for p in &self.primitives {
            let (a, b) = p.bounds();
            lo = V3::new(lo.x.min(a.x), lo.y.min(a.y), lo.z.min(a.z));
            hi = V3::new(hi.x.max(b.x), hi.y.max(b.y), hi.z.max(b.z));
        }
        let extent = (hi.x - lo.x).max(hi.y - lo.y);
        let cell = self.cell_size.max(extent / MAX_CELLS_PER_AXIS as f32);
        self.cell = cell;
        self.origin = [lo.x, lo.y];
        let nx = (((hi.x - lo.x) / cell).floor() as usize + 1).min(MAX_CELLS_PER_AXIS);
        let ny = (((hi.y - lo.y) / cell).floor() as usize + 1).min(MAX_CELLS_PER_AXIS);
        self.cells = [nx, ny];
        self.z_range = (lo.z, hi.z);
        let n = nx * ny;
        self.cell_start.resize(n + 1, 0);
        let range = |v: f32, o: f32, count: usize| -> usize {
            (((v - o) / cell).floor().max(0.0) as usize).min(count - 1)
        };
        // Counting pass, prefix sum, fill pass (CSR).
        for p in &self.primitives {
            let (a, b) = p.bounds();
            for iy in range(a.y, lo.y, ny)..=range(b.y, lo.y, ny) {
                for ix in range(a.x, lo.x, nx)..=range(b.x, lo.x, nx) {
                    self.cell_start[iy * nx + ix + 1] += 1;
                }
            }
        }
        for i in 0..n {
            self.cell_start[i + 1] += self.cell_start[i];
        }
        self.cell_items.resize(self.cell_start[n] as usize, 0);
        let mut fill = self.cell_start[..n].to_vec();
        for (index, p) in self.primitives.iter().enumerate() {
            let (a, b) = p.bounds();
            for iy in range(a.y, lo.y, ny)..=range(b.y, lo.y, ny) {
                for ix in range(a.x, lo.x, nx)..=range(b.x, lo.x, nx) {
                    let c = iy * nx + ix;
                    self.cell_items[fill[c] as usize] = index as u32;
                    fill[c] += 1;
                }
            }
        }
        self.built = true;
    }

    /// Nearest primitive hit along `o + t d` (d unit length) with `t < t_max`, among primitives
    /// drawn at `detail`. With `any`, returns the first hit found (for shadow rays).
    #[inline]
    pub fn trace(&self, o: V3, d: V3, t_max: f32, detail: u8, any: bool) -> Option<Hit> {
        debug_assert!(
            self.built,
            "Scene::build must be called after pushing primitives"
        );
        if !self.built || self.cells[0] == 0 {
            return None;
        }
        let cell = self.cell;
        let [nx, ny] = self.cells;
        let (gx0, gy0) = (self.origin[0], self.origin[1]);
        let (gx1, gy1) = (gx0 + nx as f32 * cell, gy0 + ny as f32 * cell);
        // Clip the ray to the grid's box (x, y) and the primitives' z range.
        let mut t0 = 0.0f32;
        let mut t1 = t_max;
        for (o, d, lo, hi) in [
            (o.x, d.x, gx0, gx1),
            (o.y, d.y, gy0, gy1),
            (o.z, d.z, self.z_range.0, self.z_range.1),
        ] {
            if d.abs() < 1e-12 {
                if o < lo || o > hi {
                    return None;
                }
            } else {
                let inv = 1.0 / d;
                let (a, b) = ((lo - o) * inv, (hi - o) * inv);
                let (a, b) = if a < b { (a, b) } else { (b, a) };
                t0 = t0.max(a);
                t1 = t1.min(b);
            }
        }
        if t0 > t1 || t1.is_nan() || t0.is_nan() {
            return None;
        }
        let px = o.x + d.x * t0;
        let py = o.y + d.y * t0;
        let mut ix = (((px - gx0) / cell).floor().max(0.0) as usize).min(nx - 1);
        let mut iy = (((py - gy0) / cell).floor().max(0.0) as usize).min(ny - 1);
        let step_x: isize = if d.x > 0.0 { 1 } else { -1 };
        let step_y: isize = if d.y > 0.0 { 1 } else { -1 };
        let (dt_x, mut next_x) = if d.x.abs() < 1e-12 {
            (f32::INFINITY, f32::INFINITY)
        } else {
            let edge = gx0 + (ix as f32 + if d.x > 0.0 { 1.0 } else { 0.0 }) * cell;
            (cell / d.x.abs(), (edge - o.x) / d.x)
        };
        let (dt_y, mut next_y) = if d.y.abs() < 1e-12 {
            (f32::INFINITY, f32::INFINITY)
        } else {
            let edge = gy0 + (iy as f32 + if d.y > 0.0 { 1.0 } else { 0.0 }) * cell;
            (cell / d.y.abs(), (edge - o.y) / d.y)
        };
        let mut best: Option<Hit> = None;
        let mut best_t = t1;
        loop {
            let c = iy * nx + ix;
            let (s, e) = (self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
            for &index in &self.cell_items[s..e] {
                let p = &self.primitives[index as usize];
                if detail < p.detail.0 || detail > p.detail.1 {
                    continue;
                }
                if let Some((t, part)) = intersect(&p.shape, o, d, best_t) {
                    best_t = t;
                    best = Some(Hit {
                        t,
                        primitive: index,
                        part,
                    });
                    if any {
                        return best;
                    }
                }
            }
            let exit = next_x.min(next_y);
            if exit >= best_t {
                return best;
            }
            if next_x < next_y {
                let n = ix as isize + step_x;
                if n < 0 || n >= nx as isize {
                    return best;
                }
                ix = n as usize;
                next_x += dt_x;
            } else {
                let n = iy as isize + step_y;
                if n < 0 || n >= ny as isize {
                    return best;
                }
                iy = n as usize;
                next_y += dt_y;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitive::{Material, Shape};

    fn sphere(x: f32, y: f32, r: f32) -> Primitive {
        Primitive::always(
            Shape::Sphere {
                center: [x, y, 0.0],
                radius: r,
            },
            Material::plain([1.0, 0.0, 0.0]),
        )
    }

    /// Brute force nearest hit, for comparison with the grid.
    fn brute(scene: &Scene, o: V3, d: V3, t_max: f32) -> Option<(f32, u32)> {
        let mut best = None;
        let mut bt = t_max;
        for (i, p) in scene.primitives().iter().enumerate() {
            if let Some((t, _)) = intersect(&p.shape, o, d, bt) {
                bt = t;
                best = Some((t, i as u32));
            }
        }
        best
    }

    #[test]
    fn grid_finds_the_nearest_of_a_row_of_spheres() {
        let mut s = Scene::new(Environment::default(), 4.0);
        for i in 0..10 {
            s.push(sphere(10.0 + 10.0 * i as f32, 0.0, 1.0));
        }
        s.build();
        let h = s
            .trace(V3::default(), V3::new(1.0, 0.0, 0.0), 1e6, 0, false)
            .unwrap();
        assert_eq!(h.primitive, 0);
        assert!((h.t - 9.0).abs() < 1e-4);
        // From the far end looking back.
        let h = s
            .trace(
                V3::new(200.0, 0.0, 0.0),
                V3::new(-1.0, 0.0, 0.0),
                1e6,
                0,
                false,
            )
            .unwrap();
        assert_eq!(h.primitive, 9);
        assert!((h.t - 99.0).abs() < 1e-3);
    }

    #[test]
    fn grid_agrees_with_brute_force_on_many_rays() {
        let mut s = Scene::new(Environment::default(), 5.0);
        let mut k = 1u32;
        for _ in 0..200 {
            k = crate::math::hash32(k);
            let x = (k % 1000) as f32 * 0.2 - 100.0;
            k = crate::math::hash32(k);
            let y = (k % 1000) as f32 * 0.2 - 100.0;
            s.push(sphere(x, y, 0.5 + (k % 7) as f32 * 0.4));
        }
        s.build();
        for i in 0..500 {
            k = crate::math::hash32(k ^ i);
            let a = (k % 6283) as f32 * 1e-3;
            k = crate::math::hash32(k);
            let z = ((k % 200) as f32 - 100.0) * 1e-3;
            let o = V3::new((i % 50) as f32 * 4.0 - 100.0, 0.0, 0.0);
            let d = V3::new(a.cos(), a.sin(), z).normalized();
            let g = s.trace(o, d, 300.0, 0, false).map(|h| (h.t, h.primitive));
            let b = brute(&s, o, d, 300.0);
            match (g, b) {
                (None, None) => {}
                (Some((tg, _)), Some((tb, _))) => assert!((tg - tb).abs() < 1e-3, "{tg} vs {tb}"),
                other => panic!("grid and brute force disagree: {other:?}"),
            }
        }
    }

    #[test]
    fn detail_range_hides_primitives() {
        let mut s = Scene::new(Environment::default(), 4.0);
        let mut p = sphere(10.0, 0.0, 1.0);
        p.detail = (2, 2);
        s.push(p);
        s.build();
        let d = V3::new(1.0, 0.0, 0.0);
        assert!(s.trace(V3::default(), d, 1e6, 1, false).is_none());
        assert!(s.trace(V3::default(), d, 1e6, 2, false).is_some());
        assert!(s.trace(V3::default(), d, 1e6, 3, false).is_none());
    }

    #[test]
    fn invalid_primitives_are_dropped_and_empty_scene_traces_nothing() {
        let mut s = Scene::default();
        assert!(!s.push(sphere(f32::NAN, 0.0, 1.0)));
        assert!(!s.push(sphere(0.0, 0.0, 0.0)));
        s.build();
        assert!(s
            .trace(V3::default(), V3::new(1.0, 0.0, 0.0), 1e6, 0, false)
            .is_none());
    }
}
