//! `ViewBins`: a per-frame index of the primitives in front of the camera, for primary rays.
//!
//! Every primary ray of a frame starts at the camera, so its ground projection is a half-line
//! from one point. Binning the primitives' bounding circles by the horizontal tangent
//! `s = (d · right) / (d · forward)` they subtend (tangent lines from the camera, one square root
//! per primitive) gives, per bin, the short list of primitives a ray through that bin can hit,
//! sorted near to far by their 2D distance. A ray then tests its bin's list until the next entry
//! lies beyond its nearest hit, instead of walking grid cells. Entries carry the camera-relative
//! circle terms, so the rejection test costs a few multiplies, and are stored field by field in
//! chunks of eight, so that it runs on eight of them at once. The lists are a superset of what
//! the grid would test, so the nearest hit is the same. Frames looking nearly straight up or
//! down (no usable forward direction) fall back to the grid.

use crate::math::{fmax, fmin, V3};
use crate::primitive::intersect;
use crate::scene::{Hit, Scene};

/// Distance buckets (per world unit) of the near-to-far counting sort.
const BUCKETS_PER_UNIT: f32 = 2.0;
/// Number of distance buckets; farther entries share the last one.
const BUCKETS: usize = 1024;

/// Entries a ray tests together: a bin's list is stored in chunks of this many.
const LANES: usize = 8;

/// One primitive in a bin, relative to the camera.
#[derive(Clone, Copy, Debug, Default)]
struct Entry {
    /// Camera minus circle centre (x, y).
    ox: f32,
    oy: f32,
    /// `ox² + oy² − r²`.
    cc: f32,
    zmin: f32,
    zmax: f32,
    /// Lower bound of the 2D distance from the camera to the circle (its sort key).
    near: f32,
    index: u32,
}

/// [`LANES`] consecutive entries of one bin, field by field, so that a ray's rejection tests
/// run on all of them at once (the compiler turns the lane loops into vector instructions).
/// A bin's last chunk is padded with [`Chunk::PAD`] entries, which every ray rejects.
#[derive(Clone, Copy, Debug)]
struct Chunk {
    ox: [f32; LANES],
    oy: [f32; LANES],
    cc: [f32; LANES],
    zmin: [f32; LANES],
    zmax: [f32; LANES],
    near: [f32; LANES],
    index: [u32; LANES],
}

impl Chunk {
    /// Padding: `cc = +∞` makes the discriminant −∞ for every ray with a horizontal
    /// component (the only rays that are binned), and `near = +∞` ends the ray's walk.
    const PAD: Chunk = Chunk {
        ox: [0.0; LANES],
        oy: [0.0; LANES],
        cc: [f32::INFINITY; LANES],
        zmin: [f32::INFINITY; LANES],
        zmax: [f32::NEG_INFINITY; LANES],
        near: [f32::INFINITY; LANES],
        index: [0; LANES],
    };

    fn set(&mut self, lane: usize, e: &Entry) {
        self.ox[lane] = e.ox;
        self.oy[lane] = e.oy;
        self.cc[lane] = e.cc;
        self.zmin[lane] = e.zmin;
        self.zmax[lane] = e.zmax;
        self.near[lane] = e.near;
        self.index[lane] = e.index;
    }
}

/// A visible primitive before distribution into bins.
#[derive(Clone, Copy, Debug, Default)]
struct Visible {
    entry: Entry,
    bucket: u32,
    b0: u32,
    b1: u32,
}

/// Per-frame scratch: bins of primitives over the horizontal tangent, reused between frames.
#[derive(Clone, Debug, Default)]
pub(crate) struct ViewBins {
    active: bool,
    origin: V3,
    /// Horizontal forward and right unit vectors.
    fwd: [f32; 2],
    right: [f32; 2],
    /// Tangent range covered: bins span `[−s_max, s_max]`, `scale` bins per tangent unit.
    s_max: f32,
    scale: f32,
    /// Length of the camera's (horizontal) right vector.
    right_len: f32,
    bins: usize,
    /// Bin `b`'s chunks are `chunks[start[b]..start[b + 1]]`.
    start: Vec<u32>,
    chunks: Vec<Chunk>,
    visible: Vec<Visible>,
    sorted: Vec<u32>,
    counts: Vec<u32>,
}

impl ViewBins {
    /// Indexes `scene`'s primitives drawn at `detail` within `reach` (2D world units) for rays
    /// from `origin` along `forward + u right + v up`, u, v ∈ [−1, 1], into `bins` bins.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)] // compiled into each of the renderer's instruction-set variants
    pub(crate) fn build(
        &mut self,
        scene: &Scene,
        origin: V3,
        forward: V3,
        right: V3,
        up: V3,
        detail: u8,
        reach: f32,
        bins: usize,
    ) {
        self.active = false;
        self.origin = origin;
        let fl = (forward.x * forward.x + forward.y * forward.y).sqrt();
        if fl.is_nan() || fl <= 1e-3 || !origin.is_finite() {
            return;
        }
        let fwd = [forward.x / fl, forward.y / fl];
        let rgt = [fwd[1], -fwd[0]];
        // `right` is horizontal and perpendicular to `fwd`; the forward component of a ray is
        // linear in v, so its minimum over the image is at v = ±1.
        let dh = |v: f32| (forward.x + v * up.x) * fwd[0] + (forward.y + v * up.y) * fwd[1];
        let den = fmin(dh(-1.0), dh(1.0));
        let rl = (right.x * right.x + right.y * right.y).sqrt();
        if den.is_nan() || den <= 0.05 || !rl.is_finite() {
            return;
        }
        let s_max = rl / den * 1.001 + 1e-4;
        let bins = bins.clamp(1, 512);
        let scale = bins as f32 / (2.0 * s_max);
        self.fwd = fwd;
        self.right = rgt;
        self.s_max = s_max;
        self.scale = scale;
        self.right_len = rl;
        self.bins = bins;
        self.visible.clear();
        self.counts.clear();
        self.counts.resize(BUCKETS.max(bins + 1), 0);
        let last = (bins - 1) as f32;
        for (k, it) in scene.items().iter().enumerate() {
            if detail < it.detail.0 || detail > it.detail.1 {
                continue;
            }
            let (dx, dy) = (it.cx - origin.x, it.cy - origin.y);
            let x = dx * fwd[0] + dy * fwd[1];
            let r2 = it.r2 * (1.0 + 2e-3) + 1e-6;
            if x * x > r2 && x < 0.0 {
                continue; // wholly behind the camera
            }
            let y = dx * rgt[0] + dy * rgt[1];
            let d2 = x * x + y * y;
            let r = r2.sqrt();
            let near = fmax(d2.sqrt() - r, 0.0);
            if near > reach {
                continue;
            }
            let (b0, b1) = if d2 <= r2 || x <= r {
                // Around or beside the camera: every bin (rare).
                (0.0, last)
            } else {
                let q = r * (d2 - r2).sqrt();
                let inv = 1.0 / (x * x - r2);
                let pad = 1e-3;
                let s0 = (x * y - q) * inv;
                let s1 = (x * y + q) * inv;
                let s0 = s0 - pad * (1.0 + s0.abs());
                let s1 = s1 + pad * (1.0 + s1.abs());
                if s1 < -s_max || s0 > s_max {
                    continue;
                }
                (
                    ((s0 + s_max) * scale).clamp(0.0, last),
                    ((s1 + s_max) * scale).clamp(0.0, last),
                )
            };
            let bucket = ((near * BUCKETS_PER_UNIT) as usize).min(BUCKETS - 1);
            self.counts[bucket] += 1;
            let (ox, oy) = (-dx, -dy);
            self.visible.push(Visible {
                entry: Entry {
                    ox,
                    oy,
                    cc: ox * ox + oy * oy - it.r2,
                    zmin: it.zmin,
                    zmax: it.zmax,
                    near: bucket as f32 / BUCKETS_PER_UNIT,
                    index: k as u32,
                },
                bucket: bucket as u32,
                b0: b0 as u32,
                b1: b1 as u32,
            });
        }
        // Counting sort by distance bucket.
        let mut acc = 0u32;
        for c in self.counts.iter_mut().take(BUCKETS) {
            let n = *c;
            *c = acc;
            acc += n;
        }
        self.sorted.clear();
        self.sorted.resize(self.visible.len(), 0);
        for (i, v) in self.visible.iter().enumerate() {
            let c = &mut self.counts[v.bucket as usize];
            self.sorted[*c as usize] = i as u32;
            *c += 1;
        }
        // Distribute into bins (CSR over chunks), near to far within each bin.
        self.counts.clear();
        self.counts.resize(bins, 0);
        for v in &self.visible {
            for b in v.b0..=v.b1 {
                self.counts[b as usize] += 1;
            }
        }
        self.start.clear();
        self.start.resize(bins + 1, 0);
        for b in 0..bins {
            self.start[b + 1] = self.start[b] + self.counts[b].div_ceil(LANES as u32);
        }
        self.chunks.clear();
        self.chunks.resize(self.start[bins] as usize, Chunk::PAD);
        // Next free entry per bin, counted in entries from the bin's first chunk.
        self.counts.iter_mut().for_each(|c| *c = 0);
        for &i in &self.sorted {
            let v = self.visible[i as usize];
            for b in v.b0..=v.b1 {
                let c = &mut self.counts[b as usize];
                let at = *c as usize;
                self.chunks[self.start[b as usize] as usize + at / LANES].set(at % LANES, &v.entry);
                *c += 1;
            }
        }
        self.active = true;
    }

    /// Nearest hit along `origin + t d` (d unit length, from the frame's camera) with
    /// `t < t_max` among the binned primitives; falls back to the grid when the frame or the ray
    /// is not covered.
    #[inline(always)]
    pub(crate) fn trace(&self, scene: &Scene, d: V3, t_max: f32, detail: u8) -> Option<Hit> {
        let dh = d.x * self.fwd[0] + d.y * self.fwd[1];
        if !self.active || dh.is_nan() || dh <= 1e-4 {
            return scene.trace(self.origin, d, t_max, detail, false);
        }
        let s = (d.x * self.right[0] + d.y * self.right[1]) / dh;
        let b = ((s + self.s_max) * self.scale).clamp(0.0, (self.bins - 1) as f32) as usize;
        self.trace_bin(scene, d, t_max, b)
    }

    /// Per-row factor for [`ViewBins::bin`]: rays `forward + u right + v up` of image row `v`
    /// have tangent `s = u · k`. `None` when the frame is not binned.
    #[inline]
    pub(crate) fn row(&self, forward: V3, up: V3, v: f32) -> Option<f32> {
        if !self.active {
            return None;
        }
        let den = (forward.x + v * up.x) * self.fwd[0] + (forward.y + v * up.y) * self.fwd[1];
        (den > 1e-4).then(|| self.right_len / den)
    }

    /// Bin of the ray at image coordinate `u` in a row with factor `k` (from [`ViewBins::row`]).
    #[inline]
    pub(crate) fn bin(&self, u: f32, k: f32) -> usize {
        ((u * k + self.s_max) * self.scale).clamp(0.0, (self.bins - 1) as f32) as usize
    }

    /// [`ViewBins::trace`] for a ray whose bin `b` is known (the frame must be binned).
    #[inline(always)]
    pub(crate) fn trace_bin(&self, scene: &Scene, d: V3, t_max: f32, b: usize) -> Option<Hit> {
        let o = self.origin;
        let limit = walk_limit(scene, o, d, t_max)?;
        let a = d.x * d.x + d.y * d.y;
        let inv_a = 1.0 / a;
        let len = a.sqrt();
        let mut best_t = limit;
        let mut best: Option<Hit> = None;
        let (s0, s1) = (self.start[b] as usize, self.start[b + 1] as usize);
        let prims = scene.primitives();
        for ch in &self.chunks[s0..s1] {
            if ch.near[0] > best_t * len {
                break;
            }
            // Every test below but `ta > best_t` and the walk's end is independent of the
            // nearest hit so far, so the chunk's lanes are tested at once against the hit
            // known at its start (a superset of what the entry-by-entry walk keeps), and each
            // survivor is tested again, in order, against the hit as it stands then: the same
            // float operations on the same values, so the same hit.
            let mut ta = [0.0f32; LANES];
            let mut keep = 0u32;
            for (l, ta) in ta.iter_mut().enumerate() {
                let bb = ch.ox[l] * d.x + ch.oy[l] * d.y;
                let disc = bb * bb - a * ch.cc[l];
                let sq = disc.sqrt();
                let tb = (-bb + sq) * inv_a;
                *ta = fmax((-bb - sq) * inv_a, 0.0);
                let (z0, z1) = (o.z + d.z * *ta, o.z + d.z * tb);
                let rejected = (disc < 0.0)
                    | (tb < 0.0)
                    | (*ta > best_t)
                    | (fmax(z0, z1) < ch.zmin[l])
                    | (fmin(z0, z1) > ch.zmax[l]);
                keep |= (!rejected as u32) << l;
            }
            while keep != 0 {
                let l = keep.trailing_zeros() as usize;
                keep &= keep - 1;
                // Entries are sorted near to far: the first beyond the nearest hit ends the walk.
                if ch.near[l] > best_t * len {
                    return best;
                }
                if ta[l] > best_t {
                    continue;
                }
                let index = ch.index[l];
                if let Some((t, part)) = intersect(&prims[index as usize].shape, o, d, best_t) {
                    best_t = t;
                    best = Some(Hit {
                        t,
                        primitive: index,
                        part,
                    });
                }
            }
        }
        best
    }
}

/// How far along `o + t d` (at most `t_max`) a primitive can lie: nothing lies above or below
/// the primitives' height range. `None` when nothing can be hit.
#[inline(always)]
fn walk_limit(scene: &Scene, o: V3, d: V3, t_max: f32) -> Option<f32> {
    let (zlo, zhi) = scene.z_range();
    let mut limit = t_max;
    if d.z > 1e-9 {
        limit = fmin(limit, (zhi - o.z) / d.z * (1.0 + 1e-4) + 1e-3);
    } else if d.z < -1e-9 {
        limit = fmin(limit, (zlo - o.z) / d.z * (1.0 + 1e-4) + 1e-3);
    }
    (!limit.is_nan() && limit > 0.0).then_some(limit)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::hash32;
    use crate::pinhole::Pinhole;
    use crate::scene::Environment;
    use crate::test_scenes::push_random_shapes;

    /// A random forest-like scene: cones, cylinders, spheres and boxes over 200 × 200 m.
    fn scene() -> Scene {
        let mut s = Scene::new(Environment::default(), 8.0);
        push_random_shapes(&mut s, 400, 100.0, -1.0, 0.3, &mut 7);
        s.build();
        s
    }

    /// A camera somewhere over the scene (from the hash `h`), 1 m below to 5 m above the ground.
    fn camera(h: u32, yaw: f32, pitch: f32, fov_x_deg: f32) -> Pinhole {
        Pinhole {
            position: [
                (h % 1000) as f32 * 0.2 - 100.0,
                ((h >> 10) % 1000) as f32 * 0.2 - 100.0,
                ((h >> 20) % 60) as f32 * 0.1 - 1.0,
            ],
            yaw,
            pitch,
            fov_x_deg,
        }
    }

    #[test]
    fn binned_primary_rays_find_the_same_nearest_hit_as_the_grid() {
        let s = scene();
        let mut bins = ViewBins::default();
        let (mut checked, mut binned, mut padded) = (0, 0, 0);
        for c in 0..40u32 {
            // Pitch up to ±1.2 rad.
            let cam = camera(
                hash32(c + 99),
                c as f32 * 0.7,
                ((c % 9) as f32 - 4.0) * 0.3,
                60.0,
            );
            let b = cam.basis(24, 24);
            let detail = (c % 3) as u8;
            let reach = 40.0 + (c % 5) as f32 * 60.0;
            bins.build(&s, b.origin, b.forward, b.right, b.up, detail, reach, 12);
            padded += bins
                .chunks
                .iter()
                .flat_map(|c| c.near)
                .filter(|n| n.is_infinite())
                .count();
            for i in 0..24 {
                let v = 1.0 - 2.0 * (i as f32 + 0.5) / 24.0;
                let k = bins.row(b.forward, b.up, v);
                for j in 0..24 {
                    let u = 2.0 * (j as f32 + 0.5) / 24.0 - 1.0;
                    let d = (b.forward + b.up * v + b.right * u).normalized();
                    let grid = s.trace(b.origin, d, reach, detail, false);
                    let via = match k {
                        Some(k) => {
                            let bin = bins.bin(u, k);
                            let chunked = bins.trace_bin(&s, d, reach, bin);
                            let one_by_one = trace_bin_entry_by_entry(&bins, &s, d, reach, bin);
                            assert_eq!(
                                chunked.map(|h| (h.t.to_bits(), h.primitive, h.part)),
                                one_by_one.map(|h| (h.t.to_bits(), h.primitive, h.part)),
                                "camera {c}, pixel ({i}, {j}): chunked walk"
                            );
                            binned += chunked.is_some() as usize;
                            chunked
                        }
                        None => bins.trace(&s, d, reach, detail),
                    };
                    assert_eq!(
                        grid.map(|h| h.primitive),
                        via.map(|h| h.primitive),
                        "camera {c}, pixel ({i}, {j})"
                    );
                    if let (Some(g), Some(v)) = (grid, via) {
                        assert!((g.t - v.t).abs() < 1e-4);
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 1000, "too few hits to compare ({checked})");
        assert!(
            binned > 1000 && padded > 0,
            "{binned} binned hits, {padded} padding entries"
        );
    }

    /// The walk before entries were tested in chunks: one entry at a time, in order.
    fn trace_bin_entry_by_entry(
        bins: &ViewBins,
        scene: &Scene,
        d: V3,
        t_max: f32,
        b: usize,
    ) -> Option<Hit> {
        let o = bins.origin;
        let limit = walk_limit(scene, o, d, t_max)?;
        let a = d.x * d.x + d.y * d.y;
        let inv_a = 1.0 / a;
        let len = a.sqrt();
        let mut best_t = limit;
        let mut best: Option<Hit> = None;
        let chunks = &bins.chunks[bins.start[b] as usize..bins.start[b + 1] as usize];
        for (ch, l) in chunks.iter().flat_map(|c| (0..LANES).map(move |l| (c, l))) {
            if ch.near[l] > best_t * len {
                break;
            }
            let bb = ch.ox[l] * d.x + ch.oy[l] * d.y;
            let disc = bb * bb - a * ch.cc[l];
            if disc < 0.0 {
                continue;
            }
            let sq = disc.sqrt();
            let tb = (-bb + sq) * inv_a;
            let ta = fmax((-bb - sq) * inv_a, 0.0);
            if tb < 0.0 || ta > best_t {
                continue;
            }
            let (z0, z1) = (o.z + d.z * ta, o.z + d.z * tb);
            if fmax(z0, z1) < ch.zmin[l] || fmin(z0, z1) > ch.zmax[l] {
                continue;
            }
            let p = &scene.primitives()[ch.index[l] as usize];
            if let Some((t, part)) = intersect(&p.shape, o, d, best_t) {
                best_t = t;
                best = Some(Hit {
                    t,
                    primitive: ch.index[l],
                    part,
                });
            }
        }
        best
    }

    #[test]
    fn frames_looking_straight_up_or_down_fall_back_to_the_grid() {
        let s = scene();
        let mut bins = ViewBins::default();
        let cam = Pinhole {
            position: [0.0, 0.0, 0.5],
            yaw: 0.3,
            pitch: -std::f32::consts::FRAC_PI_2,
            fov_x_deg: 60.0,
        };
        let b = cam.basis(8, 8);
        bins.build(&s, b.origin, b.forward, b.right, b.up, 2, 300.0, 8);
        assert!(!bins.active);
        assert!(bins.row(b.forward, b.up, 0.0).is_none());
        let d = (b.forward + b.right * 0.5).normalized();
        assert_eq!(
            bins.trace(&s, d, 300.0, 2).map(|h| h.primitive),
            s.trace(b.origin, d, 300.0, 2, false).map(|h| h.primitive)
        );
    }
}
