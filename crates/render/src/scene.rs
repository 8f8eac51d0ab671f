//! A `Scene`: the environment (sky, ground plane, sun) plus primitives indexed by a uniform 2D
//! grid over the ground plane, traversed per ray with a DDA (Amanatides & Woo 1987).
//!
//! The grid suits scenes that are wide and flat (a plain with trees): a ray visits only the cells
//! its ground projection crosses, and stops at the first cell whose exit lies beyond its nearest
//! hit. A scene is cleared and refilled between episodes without freeing its buffers.

use crate::math::{floor_i32, fmax, fmin, V3};
use crate::primitive::{intersect, Part, Primitive, Shape};
use crate::sun::SunGrid;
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

/// A primitive's entry in a grid cell: its vertical bounding cylinder (xy circle and z range) and
/// detail range, tested before the exact shape so most misses never touch the primitive.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Item {
    pub(crate) cx: f32,
    pub(crate) cy: f32,
    pub(crate) r2: f32,
    pub(crate) zmin: f32,
    pub(crate) zmax: f32,
    pub(crate) index: u32,
    pub(crate) detail: (u8, u8),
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
    cell_items: Vec<Item>,
    /// One bounding item per primitive (in primitive order), for per-frame view binning.
    items: Vec<Item>,
    /// Per cell: the z range its primitives occupy (empty cells: +inf, -inf).
    cell_z: Vec<(f32, f32)>,
    /// Blocks of `BLOCK × BLOCK` cells: counts per axis and z range per block.
    blocks: [usize; 2],
    block_z: Vec<(f32, f32)>,
    z_range: (f32, f32),
    sun: V3,
    /// Index of the primitives seen from the sun, for shadow rays.
    sun_grid: SunGrid,
    built: bool,
    /// Unique id of the last `build` (0: never built), so caches can tell scenes apart.
    generation: u64,
}

/// Source of [`Scene`] generation ids.
static GENERATION: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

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
            items: Vec::new(),
            cell_z: Vec::new(),
            blocks: [0; 2],
            block_z: Vec::new(),
            sun_grid: SunGrid::default(),
            z_range: (0.0, 0.0),
            sun: V3::new(0.0, 0.0, 1.0),
            built: false,
            generation: 0,
        }
    }

    /// Sets the requested grid cell size (world units, > 0; others are ignored) for the next
    /// [`Scene::build`].
    pub fn set_cell_size(&mut self, cell_size: f32) {
        if cell_size.is_finite() && cell_size > 0.0 {
            self.cell_size = cell_size;
            self.built = false;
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

    /// Unit direction towards the sun (normalised `environment.sun_direction`).
    #[inline]
    pub fn sun(&self) -> V3 {
        self.sun
    }

    pub fn primitives(&self) -> &[Primitive] {
        &self.primitives
    }

    /// Bounding items, one per primitive (valid after `build`).
    #[inline]
    pub(crate) fn items(&self) -> &[Item] {
        if self.built {
            &self.items
        } else {
            &[]
        }
    }

    /// The z range all primitives lie in (valid after `build`; empty scene: (0, 0)).
    #[inline]
    pub(crate) fn z_range(&self) -> (f32, f32) {
        self.z_range
    }

    /// (Re)builds the grid over the current primitives, reusing its buffers.
    pub fn build(&mut self) {
        self.sun = V3::from_array(self.environment.sun_direction).normalized();
        self.sun_grid.build(&self.primitives, self.sun);
        self.cell_start.clear();
        self.cell_items.clear();
        self.items.clear();
        self.cell_z.clear();
        self.block_z.clear();
        if self.primitives.is_empty() {
            self.cells = [0, 0];
            self.built = true;
            self.generation = GENERATION.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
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
        self.cell_items
            .resize(self.cell_start[n] as usize, Item::default());
        self.cell_z.resize(n, (f32::INFINITY, f32::NEG_INFINITY));
        let mut fill = self.cell_start[..n].to_vec();
        for (index, p) in self.primitives.iter().enumerate() {
            let (a, b) = p.bounds();
            let (hx, hy) = (0.5 * (b.x - a.x), 0.5 * (b.y - a.y));
            // Round shapes: their own radius; boxes: the half diagonal.
            let r2 = match p.shape {
                Shape::Sphere { radius, .. }
                | Shape::Cylinder { radius, .. }
                | Shape::Cone { radius, .. } => radius * radius,
                Shape::Box { .. } => hx * hx + hy * hy,
            };
            let item = Item {
                cx: 0.5 * (a.x + b.x),
                cy: 0.5 * (a.y + b.y),
                r2: r2 * (1.0 + 1e-4) + 1e-6,
                zmin: a.z,
                zmax: b.z,
                index: index as u32,
                detail: p.detail,
            };
            self.items.push(item);
            for iy in range(a.y, lo.y, ny)..=range(b.y, lo.y, ny) {
                for ix in range(a.x, lo.x, nx)..=range(b.x, lo.x, nx) {
                    let c = iy * nx + ix;
                    self.cell_items[fill[c] as usize] = item;
                    fill[c] += 1;
                    let z = &mut self.cell_z[c];
                    *z = (z.0.min(a.z), z.1.max(b.z));
                }
            }
        }
        let (bx, by) = (nx.div_ceil(BLOCK), ny.div_ceil(BLOCK));
        self.blocks = [bx, by];
        self.block_z
            .resize(bx * by, (f32::INFINITY, f32::NEG_INFINITY));
        for iy in 0..ny {
            for ix in 0..nx {
                let (lo, hi) = self.cell_z[iy * nx + ix];
                let b = &mut self.block_z[(iy / BLOCK) * bx + ix / BLOCK];
                *b = (b.0.min(lo), b.1.max(hi));
            }
        }
        self.built = true;
        self.generation = GENERATION.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }

    /// Id of the last build (unique per process; 0 before the first build).
    #[inline]
    pub(crate) fn generation(&self) -> u64 {
        if self.built {
            self.generation
        } else {
            0
        }
    }

    /// The grid's xy extent `(min, max)` (valid after `build`; empty scene: `None`).
    pub(crate) fn extent(&self) -> Option<([f32; 2], [f32; 2])> {
        if !self.built || self.cells[0] == 0 {
            return None;
        }
        let [nx, ny] = self.cells;
        let o = self.origin;
        Some((
            o,
            [o[0] + nx as f32 * self.cell, o[1] + ny as f32 * self.cell],
        ))
    }

    /// Whether the ray from `p` towards the sun ([`Scene::sun`]) hits a primitive drawn at
    /// `detail`: the same answer as an any-hit [`Scene::trace`] along the sun, from an index of
    /// the primitives as seen from the sun.
    #[inline(always)]
    pub fn in_shadow(&self, p: V3, detail: u8) -> bool {
        debug_assert!(
            self.built,
            "Scene::build must be called after pushing primitives"
        );
        self.built && self.sun_grid.blocked(&self.primitives, p, detail)
    }

    /// Nearest primitive hit along `o + t d` (d unit length) with `t < t_max`, among primitives
    /// drawn at `detail`. With `any`, returns the first hit found (for shadow rays).
    ///
    /// Two-level traversal: a DDA over blocks of `BLOCK × BLOCK` cells skips blocks the ray
    /// passes wholly above or below (the sky above the canopy), then a DDA over the block's cells
    /// tests each cell's primitives, bounding cylinder first.
    #[inline(always)]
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
        let ray = RayInfo::new(o, d);
        let mut t0 = 0.0f32;
        let mut t1 = t_max;
        for (o, inv, lo, hi) in [
            (o.x, ray.inv_dx, gx0, gx1),
            (o.y, ray.inv_dy, gy0, gy1),
            (o.z, ray.inv_dz, self.z_range.0, self.z_range.1),
        ] {
            if !inv.is_finite() {
                if o < lo || o > hi {
                    return None;
                }
            } else {
                let (a, b) = ((lo - o) * inv, (hi - o) * inv);
                let (a, b) = if a < b { (a, b) } else { (b, a) };
                t0 = fmax(t0, a);
                t1 = fmin(t1, b);
            }
        }
        if t0.is_nan() || t1.is_nan() || t0 > t1 {
            return None;
        }
        let mut best = Best { hit: None, t: t1 };
        let [bx, by] = self.blocks;
        let bcell = cell * BLOCK as f32;
        let mut coarse = Dda::new(&ray, t0, [gx0, gy0], bcell, [0, bx], [0, by]);
        loop {
            let (bix, biy) = (coarse.ix, coarse.iy);
            let t_exit = fmin(coarse.exit(), best.t);
            let (za, zb) = (o.z + d.z * coarse.t, o.z + d.z * t_exit);
            let (zlo, zhi) = self.block_z[biy * bx + bix];
            if fmax(za, zb) >= zlo && fmin(za, zb) <= zhi {
                let xr = [bix * BLOCK, ((bix + 1) * BLOCK).min(nx)];
                let yr = [biy * BLOCK, ((biy + 1) * BLOCK).min(ny)];
                let mut fine = Dda::new(&ray, coarse.t, [gx0, gy0], cell, xr, yr);
                loop {
                    let t_cell_exit = fmin(fmin(fine.exit(), t_exit), best.t);
                    if self.visit(
                        fine.iy * nx + fine.ix,
                        &ray,
                        fine.t,
                        t_cell_exit,
                        detail,
                        any,
                        &mut best,
                    ) {
                        return best.hit;
                    }
                    if t_cell_exit >= fmin(t_exit, best.t) || !fine.step() {
                        break;
                    }
                }
            }
            if t_exit >= best.t || !coarse.step() {
                return best.hit;
            }
        }
    }

    /// Tests the primitives of cell `c` for the ray's span `[t_enter, t_exit]`; returns true when
    /// an any-hit query is answered.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn visit(
        &self,
        c: usize,
        ray: &RayInfo,
        t_enter: f32,
        t_exit: f32,
        detail: u8,
        any: bool,
        best: &mut Best,
    ) -> bool {
        let (o, d) = (ray.o, ray.d);
        // Skip cells whose primitives lie wholly above or below the ray's span in the cell.
        let (za, zb) = (o.z + d.z * t_enter, o.z + d.z * t_exit);
        let (zlo, zhi) = self.cell_z[c];
        if fmax(za, zb) < zlo || fmin(za, zb) > zhi {
            return false;
        }
        let (s, e) = (self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
        for item in &self.cell_items[s..e] {
            if detail < item.detail.0 || detail > item.detail.1 {
                continue;
            }
            // Bounding cylinder: the ray's t-span inside the xy circle, then z overlap.
            let (ox, oy) = (o.x - item.cx, o.y - item.cy);
            let cc = ox * ox + oy * oy - item.r2;
            if ray.a_xy > 1e-12 {
                let b = ox * d.x + oy * d.y;
                let disc = b * b - ray.a_xy * cc;
                if disc < 0.0 {
                    continue;
                }
                let sq = disc.sqrt();
                let ta = fmax((-b - sq) * ray.inv_a_xy, 0.0);
                let tb = (-b + sq) * ray.inv_a_xy;
                if tb < 0.0 || ta > best.t {
                    continue;
                }
                let (z0, z1) = (o.z + d.z * ta, o.z + d.z * tb);
                if fmax(z0, z1) < item.zmin || fmin(z0, z1) > item.zmax {
                    continue;
                }
            } else if cc > 0.0 {
                continue;
            }
            let p = &self.primitives[item.index as usize];
            if let Some((t, part)) = intersect(&p.shape, o, d, best.t) {
                best.t = t;
                best.hit = Some(Hit {
                    t,
                    primitive: item.index,
                    part,
                });
                if any {
                    return true;
                }
            }
        }
        false
    }
}

/// Cells per block side in the coarse level of the grid.
const BLOCK: usize = 8;

/// Per-ray constants.
struct RayInfo {
    o: V3,
    d: V3,
    inv_dx: f32,
    inv_dy: f32,
    inv_dz: f32,
    a_xy: f32,
    inv_a_xy: f32,
}

impl RayInfo {
    #[inline]
    fn new(o: V3, d: V3) -> Self {
        let inv = |v: f32| {
            if v.abs() < 1e-12 {
                f32::INFINITY
            } else {
                1.0 / v
            }
        };
        let a_xy = d.x * d.x + d.y * d.y;
        Self {
            o,
            d,
            inv_dx: inv(d.x),
            inv_dz: inv(d.z),
            inv_dy: inv(d.y),
            a_xy,
            inv_a_xy: if a_xy > 1e-12 { 1.0 / a_xy } else { 0.0 },
        }
    }
}

/// The nearest hit so far and its distance (the traversal's far limit).
struct Best {
    hit: Option<Hit>,
    t: f32,
}

/// Amanatides–Woo 2D traversal over cells `x_range × y_range` (half-open) of a grid with the
/// given origin and cell size, starting at ray parameter `t`.
struct Dda {
    ix: usize,
    iy: usize,
    range: [usize; 4],
    step_x: isize,
    step_y: isize,
    next_x: f32,
    next_y: f32,
    dt_x: f32,
    dt_y: f32,
    /// Ray parameter where the current cell is entered.
    t: f32,
}

impl Dda {
    #[inline(always)]
    fn new(
        ray: &RayInfo,
        t: f32,
        origin: [f32; 2],
        cell: f32,
        xr: [usize; 2],
        yr: [usize; 2],
    ) -> Self {
        let (o, d) = (ray.o, ray.d);
        let px = o.x + d.x * t;
        let py = o.y + d.y * t;
        let clamp = |v: f32, r: [usize; 2]| (floor_i32(v).max(0) as usize).clamp(r[0], r[1] - 1);
        let inv_cell = 1.0 / cell;
        let ix = clamp((px - origin[0]) * inv_cell, xr);
        let iy = clamp((py - origin[1]) * inv_cell, yr);
        let axis = |i: usize, dv: f32, inv: f32, ov: f32, g0: f32| -> (f32, f32) {
            if !inv.is_finite() {
                (f32::INFINITY, f32::INFINITY)
            } else {
                let edge = g0 + (i as f32 + if dv > 0.0 { 1.0 } else { 0.0 }) * cell;
                (cell * inv.abs(), (edge - ov) * inv)
            }
        };
        let (dt_x, next_x) = axis(ix, d.x, ray.inv_dx, o.x, origin[0]);
        let (dt_y, next_y) = axis(iy, d.y, ray.inv_dy, o.y, origin[1]);
        Self {
            ix,
            iy,
            range: [xr[0], xr[1], yr[0], yr[1]],
            step_x: if d.x > 0.0 { 1 } else { -1 },
            step_y: if d.y > 0.0 { 1 } else { -1 },
            next_x,
            next_y,
            dt_x,
            dt_y,
            t,
        }
    }

    /// Ray parameter where the current cell is left.
    #[inline(always)]
    fn exit(&self) -> f32 {
        fmin(self.next_x, self.next_y)
    }

    /// Moves to the next cell; false when leaving the range.
    #[inline(always)]
    fn step(&mut self) -> bool {
        if self.next_x < self.next_y {
            let n = self.ix as isize + self.step_x;
            if n < self.range[0] as isize || n >= self.range[1] as isize {
                return false;
            }
            self.ix = n as usize;
            self.t = self.next_x;
            self.next_x += self.dt_x;
        } else {
            let n = self.iy as isize + self.step_y;
            if n < self.range[2] as isize || n >= self.range[3] as isize {
                return false;
            }
            self.iy = n as usize;
            self.t = self.next_y;
            self.next_y += self.dt_y;
        }
        true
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
