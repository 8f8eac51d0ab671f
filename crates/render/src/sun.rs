//! `SunGrid`: an orthographic index of the primitives as seen from the sun, for shadow rays.
//!
//! Every shadow ray has the same direction (towards the sun), so the primitives that can block
//! one are those whose projection on the plane perpendicular to the sun covers the ray's start
//! point and which extend beyond that point along the sun. The grid stores, per cell of that
//! plane, the primitives whose projected bounding box (of their 8 box corners) overlaps the
//! cell; a query looks at one cell, rejects by the projected box and the sun-axis extent, and
//! tests the exact shape only for the rest. It is built with the scene, in O(primitives).

use crate::math::{floor_i32, V3};
use crate::primitive::{intersect, Primitive};

/// Cell edge (world units) on the plane perpendicular to the sun.
const CELL: f32 = 2.0;
/// Most cells per axis.
const MAX_CELLS: usize = 1024;

#[derive(Clone, Copy, Debug, Default)]
struct Entry {
    a0: f32,
    a1: f32,
    b0: f32,
    b1: f32,
    /// Largest sun-axis coordinate of the primitive's box.
    w1: f32,
    index: u32,
    detail: (u8, u8),
}

#[derive(Clone, Debug, Default)]
pub(crate) struct SunGrid {
    sun: V3,
    e1: V3,
    e2: V3,
    origin: [f32; 2],
    inv_cell: f32,
    size: [usize; 2],
    start: Vec<u32>,
    entries: Vec<Entry>,
    /// Scratch of the build: per primitive, its projected box.
    boxes: Vec<Entry>,
}

impl SunGrid {
    /// Indexes `primitives` for shadow rays along unit `sun`.
    pub(crate) fn build(&mut self, primitives: &[Primitive], sun: V3) {
        self.sun = sun;
        let helper = if sun.z.abs() < 0.9 {
            V3::new(0.0, 0.0, 1.0)
        } else {
            V3::new(1.0, 0.0, 0.0)
        };
        self.e1 = sun.cross(helper).normalized();
        self.e2 = sun.cross(self.e1).normalized();
        self.boxes.clear();
        self.start.clear();
        self.entries.clear();
        self.size = [0, 0];
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for (k, p) in primitives.iter().enumerate() {
            let (mn, mx) = p.bounds();
            let mut e = Entry {
                a0: f32::INFINITY,
                a1: f32::NEG_INFINITY,
                b0: f32::INFINITY,
                b1: f32::NEG_INFINITY,
                w1: f32::NEG_INFINITY,
                index: k as u32,
                detail: p.detail,
            };
            for c in 0..8 {
                let q = V3::new(
                    if c & 1 == 0 { mn.x } else { mx.x },
                    if c & 2 == 0 { mn.y } else { mx.y },
                    if c & 4 == 0 { mn.z } else { mx.z },
                );
                let (a, b, w) = (q.dot(self.e1), q.dot(self.e2), q.dot(sun));
                e.a0 = e.a0.min(a);
                e.a1 = e.a1.max(a);
                e.b0 = e.b0.min(b);
                e.b1 = e.b1.max(b);
                e.w1 = e.w1.max(w);
            }
            // Padding against rounding: the query must never miss a primitive it touches.
            let pad = 1e-3 * (1.0 + e.a1.abs().max(e.b1.abs()).max(e.a0.abs()).max(e.b0.abs()));
            e.a0 -= pad;
            e.b0 -= pad;
            e.a1 += pad;
            e.b1 += pad;
            e.w1 += pad;
            lo = [lo[0].min(e.a0), lo[1].min(e.b0)];
            hi = [hi[0].max(e.a1), hi[1].max(e.b1)];
            self.boxes.push(e);
        }
        if self.boxes.is_empty() {
            return;
        }
        let cell = CELL.max((hi[0] - lo[0]).max(hi[1] - lo[1]) / MAX_CELLS as f32);
        let inv = 1.0 / cell;
        let n = |l: f32, h: f32| (((h - l) * inv) as usize + 1).min(MAX_CELLS);
        let (nx, ny) = (n(lo[0], hi[0]), n(lo[1], hi[1]));
        self.origin = lo;
        self.inv_cell = inv;
        self.size = [nx, ny];
        let idx = |v: f32, o: f32, n: usize| (floor_i32((v - o) * inv).max(0) as usize).min(n - 1);
        self.start.resize(nx * ny + 1, 0);
        for e in &self.boxes {
            for iy in idx(e.b0, lo[1], ny)..=idx(e.b1, lo[1], ny) {
                for ix in idx(e.a0, lo[0], nx)..=idx(e.a1, lo[0], nx) {
                    self.start[iy * nx + ix + 1] += 1;
                }
            }
        }
        for c in 0..nx * ny {
            self.start[c + 1] += self.start[c];
        }
        self.entries
            .resize(self.start[nx * ny] as usize, Entry::default());
        let mut fill = self.start[..nx * ny].to_vec();
        for e in &self.boxes {
            for iy in idx(e.b0, lo[1], ny)..=idx(e.b1, lo[1], ny) {
                for ix in idx(e.a0, lo[0], nx)..=idx(e.a1, lo[0], nx) {
                    let c = iy * nx + ix;
                    self.entries[fill[c] as usize] = *e;
                    fill[c] += 1;
                }
            }
        }
    }

    /// Whether the ray from `p` towards the sun hits a primitive drawn at `detail`.
    #[inline(always)]
    pub(crate) fn blocked(&self, primitives: &[Primitive], p: V3, detail: u8) -> bool {
        let [nx, ny] = self.size;
        if nx == 0 {
            return false;
        }
        let (a, b, w) = (p.dot(self.e1), p.dot(self.e2), p.dot(self.sun));
        let ix = floor_i32((a - self.origin[0]) * self.inv_cell);
        let iy = floor_i32((b - self.origin[1]) * self.inv_cell);
        if ix < 0 || iy < 0 || ix >= nx as i32 || iy >= ny as i32 {
            return false;
        }
        let c = iy as usize * nx + ix as usize;
        let (s, e) = (self.start[c] as usize, self.start[c + 1] as usize);
        for en in &self.entries[s..e] {
            if en.w1 < w
                || a < en.a0
                || a > en.a1
                || b < en.b0
                || b > en.b1
                || detail < en.detail.0
                || detail > en.detail.1
            {
                continue;
            }
            let prim = &primitives[en.index as usize];
            if intersect(&prim.shape, p, self.sun, f32::INFINITY).is_some() {
                return true;
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use crate::math::{hash32, V3};
    use crate::scene::{Environment, Scene};
    use crate::test_scenes::push_random_shapes;

    #[test]
    fn sun_grid_agrees_with_any_hit_grid_traces() {
        for (n, sun) in [[0.45, 0.30, 0.84], [0.0, 0.0, 1.0], [-0.7, 0.2, 0.3]]
            .into_iter()
            .enumerate()
        {
            let mut s = Scene::new(
                Environment {
                    sun_direction: sun,
                    ..Environment::default()
                },
                6.0,
            );
            let mut k = 11u32 + n as u32;
            push_random_shapes(&mut s, 300, 50.0, 0.0, 0.2, &mut k);
            let mut r = |m: u32| {
                k = hash32(k);
                (k % m) as f32
            };
            s.build();
            let (mut shadowed, mut lit) = (0, 0);
            for i in 0..4000 {
                let p = V3::new(r(1200) * 0.1 - 60.0, r(1200) * 0.1 - 60.0, r(80) * 0.1);
                let detail = (i % 3) as u8;
                let grid = s.trace(p, s.sun(), f32::INFINITY, detail, true).is_some();
                assert_eq!(s.in_shadow(p, detail), grid, "sun {n}, point {p:?}");
                if grid {
                    shadowed += 1;
                } else {
                    lit += 1;
                }
            }
            assert!(
                shadowed > 100 && lit > 100,
                "{shadowed} shadowed, {lit} lit"
            );
        }
    }
}
