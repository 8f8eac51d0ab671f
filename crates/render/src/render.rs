//! The `Renderer`: casts one or more rays per internal pixel into a `Scene`, shades them as the
//! `FidelityProfile` says, and writes the caller's RGB u8 buffer, resizing if the profile renders
//! at a lower internal resolution.
//!
//! It owns only scratch buffers and caches, reused between frames: the per-frame view bins of
//! primary rays and the ground shadow map of the current scene (cleared when the scene is
//! rebuilt). After the first frames of a given size and scene extent, rendering allocates
//! nothing. It is single-threaded; parallelism comes from rendering several environments at
//! once, each with its own `Renderer`. The image depends only on the scene, camera and profile,
//! never on which frames were rendered before (the shadow map stores values that do not depend
//! on the order they were filled in).

use crate::math::{mix, value_noise, V3};
use crate::pinhole::{Basis, Pinhole};
use crate::primitive::{normal, Part, Pattern, Shape};
use crate::profile::{FidelityProfile, Shading, Upsample};
use crate::scene::Scene;
use crate::shadow::GroundShadows;
use crate::view::ViewBins;

/// Ambient light fraction for lit shading.
const AMBIENT: f32 = 0.50;
/// Sun (diffuse) light fraction for lit shading.
const DIFFUSE: f32 = 0.62;
/// Offset along the normal where shadow rays start.
const SHADOW_BIAS: f32 = 0.02;

/// The label [`Renderer::render_planes`] writes where a primary ray meets nothing within the
/// draw distance: the sky, or the ground beyond it drawn as horizon haze.
pub const SKY_LABEL: u8 = 0;
/// The label of a primary ray that meets the ground plane within the draw distance.
pub const GROUND_LABEL: u8 = 1;
/// The depth of a ray that meets nothing within the draw distance, metres; hits further than
/// this (only with a draw distance beyond it) are written as this value too.
pub const DEPTH_FAR: f32 = 1000.0;

/// Per-pixel planes written beside the RGB image by [`Renderer::render_planes`], each
/// `height × width`, row-major, from the same primary rays as the colours.
///
/// At a level with a reduced internal resolution both are computed at that resolution and
/// resized to the output by nearest neighbour (whatever the RGB filter: a depth or a label is
/// never blended); with supersampling, a pixel takes the nearest of its sub-rays' hits. They
/// describe the scene *as the level draws it*: primitives outside its detail range and
/// anything beyond its draw distance are not there.
#[derive(Debug, Default)]
pub struct Planes<'a> {
    /// Metres along the ray from the camera to its first hit, in `(0, DEPTH_FAR]`;
    /// [`DEPTH_FAR`] where it meets nothing within the draw distance. Fog does not change it.
    pub depth: Option<&'a mut [f32]>,
    /// What the ray hit first: the primitive's [`label`](crate::Primitive::label),
    /// [`GROUND_LABEL`] or [`SKY_LABEL`].
    pub labels: Option<&'a mut [u8]>,
}

/// Scratch state for rendering frames; cheap to create, reusable across scenes and sizes.
#[derive(Clone, Debug, Default)]
pub struct Renderer {
    /// Colours at the internal resolution: the whole frame when it is upsampled, else the row
    /// being rendered (quantised into the output when it is done).
    internal: Vec<[f32; 3]>,
    /// Per output column: source columns and weight of the second (nearest: weight 0).
    columns: Vec<(u32, u32, f32)>,
    /// Per-frame index of the primitives in view, for primary rays.
    bins: ViewBins,
    /// Image u coordinate per internal column.
    us: Vec<f32>,
    /// The current row's primary ray directions.
    rays: RowRays,
    /// Lazily traced sun visibility of the ground, kept while the scene is unchanged.
    shadows: GroundShadows,
    /// Depth and label per internal pixel, for [`Renderer::render_planes`].
    internal_hits: Vec<(f32, u8)>,
}

impl Renderer {
    pub fn new() -> Self {
        Self::default()
    }

    /// Renders `scene` seen by `camera` at `profile` into `out`, an RGB u8 image of
    /// `height × width` in row-major order (row 0 at the top).
    ///
    /// # Panics
    /// If `out.len() != height * width * 3`.
    pub fn render(
        &mut self,
        scene: &Scene,
        camera: &Pinhole,
        profile: &FidelityProfile,
        height: usize,
        width: usize,
        out: &mut [u8],
    ) {
        assert_rgb_len(out, height, width);
        self.dispatch::<false>(scene, camera, profile, height, width, out);
    }

    /// [`Renderer::render`], also writing the [`Planes`] given (depth, labels); the RGB image is
    /// the same bytes as `render`'s.
    ///
    /// # Panics
    /// If `out.len() != height * width * 3` or a plane's length is not `height * width`.
    #[allow(clippy::too_many_arguments)]
    pub fn render_planes(
        &mut self,
        scene: &Scene,
        camera: &Pinhole,
        profile: &FidelityProfile,
        height: usize,
        width: usize,
        out: &mut [u8],
        mut planes: Planes<'_>,
    ) {
        if planes.depth.is_none() && planes.labels.is_none() {
            return self.render(scene, camera, profile, height, width, out);
        }
        assert_rgb_len(out, height, width);
        for (name, len) in [
            ("depth", planes.depth.as_ref().map(|p| p.len())),
            ("labels", planes.labels.as_ref().map(|p| p.len())),
        ] {
            if let Some(len) = len {
                assert_eq!(
                    len,
                    height * width,
                    "the {name} plane must hold height * width values"
                );
            }
        }
        self.dispatch::<true>(scene, camera, profile, height, width, out);
        self.write_planes(profile, height, width, &mut planes);
    }

    /// The frame in the AVX2 copy where the CPU has it, else in the portable one.
    #[inline(always)]
    fn dispatch<const HITS: bool>(
        &mut self,
        scene: &Scene,
        camera: &Pinhole,
        profile: &FidelityProfile,
        height: usize,
        width: usize,
        out: &mut [u8],
    ) {
        #[cfg(target_arch = "x86_64")]
        if runs_avx2_copy() {
            // SAFETY: the CPU has every feature `render_avx2` is compiled for.
            unsafe { self.render_avx2::<HITS>(scene, camera, profile, height, width, out) };
            return;
        }
        self.render_frame::<HITS>(scene, camera, profile, height, width, out);
    }

    /// [`Renderer::render`]'s frame compiled for AVX2 and FMA, chosen at run time so that the
    /// binary still runs on any x86-64 CPU. The images are byte-identical to the portable
    /// build's: Rust never fuses `a * b + c` into an FMA or reorders float operations, so the
    /// extra instructions change how fast the same IEEE operations run, not their results
    /// (tested below). One function per `HITS`, so that the RGB-only frame is compiled as if
    /// the planes did not exist.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
    unsafe fn render_avx2<const HITS: bool>(
        &mut self,
        scene: &Scene,
        camera: &Pinhole,
        profile: &FidelityProfile,
        height: usize,
        width: usize,
        out: &mut [u8],
    ) {
        self.render_frame::<HITS>(scene, camera, profile, height, width, out);
    }

    /// The frame itself; with `HITS`, each internal pixel's depth and label are also kept in
    /// `internal_hits` (a separate copy, so that an RGB-only frame does no extra work). Everything
    /// on its per-pixel path is `#[inline(always)]`, so that each caller (the portable `render`
    /// and `render_avx2`) gets its own copy compiled for its instruction set.
    #[inline(always)]
    fn render_frame<const HITS: bool>(
        &mut self,
        scene: &Scene,
        camera: &Pinhole,
        profile: &FidelityProfile,
        height: usize,
        width: usize,
        out: &mut [u8],
    ) {
        if height == 0 || width == 0 {
            return;
        }
        let (ih, iw) = profile.internal_size(height, width);
        let basis = camera.basis(ih, iw);
        let ss = profile.supersample.clamp(1, 4) as usize;
        self.bins.build(
            scene,
            basis.origin,
            basis.forward,
            basis.right,
            basis.up,
            profile.max_detail,
            profile.draw_distance,
            // Wide bins: a ray tests its bin's entries several at a time, so a longer list
            // costs less than the duplicates that narrower bins add to the build.
            (iw / 2).max(4),
        );
        let mut far = f32::INFINITY;
        if profile.shadows && profile.shading == Shading::Lit {
            self.shadows.prepare(scene, profile.max_detail);
            // Angular size of an internal pixel at the image centre.
            let r = basis.right;
            far = self
                .shadows
                .far_distance(2.0 * (r.x * r.x + r.y * r.y).sqrt() / (iw as f32 * ss as f32));
        }
        let bins = &self.bins;
        let shadows = &mut self.shadows;
        let full = (ih, iw) == (height, width);
        self.internal.clear();
        self.internal.reserve(ih * iw);
        self.internal_hits.clear();
        if HITS {
            self.internal_hits.reserve(ih * iw);
        }
        // Image coordinates per column, computed once per frame.
        self.us.clear();
        self.us
            .extend((0..iw).map(|j| 2.0 * (j as f32 + 0.5) / iw as f32 - 1.0));
        for i in 0..ih {
            let v = 1.0 - 2.0 * (i as f32 + 0.5) / ih as f32;
            let row_start = self.internal.len();
            if ss == 1 {
                let row = basis.forward + basis.up * v;
                let k = bins.row(basis.forward, basis.up, v);
                self.rays.directions(row, basis.right, &self.us);
                for (j, &u) in self.us.iter().enumerate() {
                    let bin = k.map(|k| bins.bin(u, k));
                    let s = shade_with(
                        scene,
                        profile,
                        basis.origin,
                        self.rays.get(j),
                        Some((bins, bin, far, &mut *shadows)),
                    );
                    self.internal.push(s.colour);
                    if HITS {
                        self.internal_hits.push((s.depth, s.label));
                    }
                }
            } else {
                for j in 0..iw {
                    let s =
                        supersampled(scene, profile, bins, far, shadows, &basis, i, j, ih, iw, ss);
                    self.internal.push(s.colour);
                    if HITS {
                        self.internal_hits.push((s.depth, s.label));
                    }
                }
            }
            if full {
                let colours = self.internal[row_start..].as_flattened();
                quantize_into(colours, &mut out[i * iw * 3..(i + 1) * iw * 3]);
                self.internal.truncate(row_start);
            }
        }
        if full {
            return;
        }
        // Source columns per output column, computed once per frame (no division per pixel).
        let bilinear = profile.upsample == Upsample::Bilinear;
        let map = |o: usize, n_out: usize, n_in: usize| -> (u32, u32, f32) {
            if bilinear {
                let x = ((o as f32 + 0.5) * n_in as f32 / n_out as f32 - 0.5)
                    .clamp(0.0, (n_in - 1) as f32);
                let x0 = x as usize;
                (x0 as u32, (x0 + 1).min(n_in - 1) as u32, x - x0 as f32)
            } else {
                let x = (o * n_in / n_out).min(n_in - 1) as u32;
                (x, x, 0.0)
            }
        };
        self.columns.clear();
        self.columns.extend((0..width).map(|j| map(j, width, iw)));
        let src = &self.internal;
        for i in 0..height {
            let (y0, y1, ty) = map(i, height, ih);
            let row0 = &src[y0 as usize * iw..(y0 as usize + 1) * iw];
            let row1 = &src[y1 as usize * iw..(y1 as usize + 1) * iw];
            let dst = &mut out[i * width * 3..(i + 1) * width * 3];
            if bilinear {
                for (px, &(x0, x1, tx)) in dst.chunks_exact_mut(3).zip(&self.columns) {
                    let top = mix(row0[x0 as usize], row0[x1 as usize], tx);
                    let bottom = mix(row1[x0 as usize], row1[x1 as usize], tx);
                    px.copy_from_slice(&quantize(mix(top, bottom, ty)));
                }
            } else {
                for (px, &(x0, _, _)) in dst.chunks_exact_mut(3).zip(&self.columns) {
                    px.copy_from_slice(&quantize(row0[x0 as usize]));
                }
            }
        }
    }
}

impl Renderer {
    /// Copies the last frame's internal depths and labels into `planes`, resized to
    /// `height × width` by nearest neighbour (the index map of the RGB image's nearest filter).
    fn write_planes(
        &self,
        profile: &FidelityProfile,
        height: usize,
        width: usize,
        planes: &mut Planes<'_>,
    ) {
        let (ih, iw) = profile.internal_size(height, width);
        let nearest = |o: usize, n_out: usize, n_in: usize| (o * n_in / n_out).min(n_in - 1);
        for i in 0..height {
            let row = &self.internal_hits[nearest(i, height, ih) * iw..][..iw];
            let pixels = (0..width).map(|j| row[nearest(j, width, iw)]);
            if let Some(depth) = planes.depth.as_deref_mut() {
                for (d, (t, _)) in depth[i * width..(i + 1) * width]
                    .iter_mut()
                    .zip(pixels.clone())
                {
                    *d = t;
                }
            }
            if let Some(labels) = planes.labels.as_deref_mut() {
                for (l, (_, label)) in labels[i * width..(i + 1) * width].iter_mut().zip(pixels) {
                    *l = label;
                }
            }
        }
    }
}

/// The caller's RGB buffer must hold the whole image.
fn assert_rgb_len(out: &[u8], height: usize, width: usize) {
    assert_eq!(
        out.len(),
        height * width * 3,
        "output buffer must hold height * width * 3 bytes"
    );
}

/// Whether this CPU runs [`Renderer::render`]'s AVX2 variant: it has the features, and the
/// environment variable `FICL_RENDER_PORTABLE` is unset or empty (set it to time the portable
/// code in the same binary, as `benches/README.md` does). Read once per process.
#[cfg(target_arch = "x86_64")]
fn runs_avx2_copy() -> bool {
    static CHOICE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *CHOICE.get_or_init(|| {
        let forced_portable =
            std::env::var_os("FICL_RENDER_PORTABLE").is_some_and(|v| !v.is_empty());
        !forced_portable && cpu_has_avx2_variant_features()
    })
}

/// Whether the CPU has every feature `Renderer::render_avx2` is compiled for.
#[cfg(target_arch = "x86_64")]
fn cpu_has_avx2_variant_features() -> bool {
    std::is_x86_feature_detected!("avx2")
        && std::is_x86_feature_detected!("fma")
        && std::is_x86_feature_detected!("bmi1")
        && std::is_x86_feature_detected!("bmi2")
        && std::is_x86_feature_detected!("lzcnt")
        && std::is_x86_feature_detected!("popcnt")
}

/// Linear [0, 1] colour to u8; non-finite channels (which shading never produces) become 0.
#[inline(always)]
fn quantize(c: [f32; 3]) -> [u8; 3] {
    [
        quantize_channel(c[0]),
        quantize_channel(c[1]),
        quantize_channel(c[2]),
    ]
}

#[inline(always)]
fn quantize_channel(v: f32) -> u8 {
    // A select rather than a branch, so that a row's channels quantize in vector registers.
    let scaled = if v.is_finite() {
        v.clamp(0.0, 1.0) * 255.0 + 0.5
    } else {
        0.0
    };
    scaled as u8
}

/// [`quantize`] over a row of channels (`out.len() == colours.len()`).
#[inline(always)]
fn quantize_into(colours: &[f32], out: &mut [u8]) {
    for (o, &c) in out.iter_mut().zip(colours) {
        *o = quantize_channel(c);
    }
}

/// One image row's primary ray directions, component by component, so that they are made
/// and normalised in vector registers.
#[derive(Clone, Debug, Default)]
struct RowRays {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
}

impl RowRays {
    /// The unit directions of `row + right · u` for every `u` of `us`.
    #[inline(always)]
    fn directions(&mut self, row: V3, right: V3, us: &[f32]) {
        let n = us.len();
        for c in [&mut self.x, &mut self.y, &mut self.z] {
            c.resize(n, 0.0);
        }
        let (x, y, z) = (&mut self.x[..n], &mut self.y[..n], &mut self.z[..n]);
        for (j, &u) in us.iter().enumerate() {
            let d = (row + right * u).normalized();
            (x[j], y[j], z[j]) = (d.x, d.y, d.z);
        }
    }

    #[inline(always)]
    fn get(&self, j: usize) -> V3 {
        V3::new(self.x[j], self.y[j], self.z[j])
    }
}

/// Colour of internal pixel (i, j), averaging `ss × ss` sub-pixel rays.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn supersampled(
    scene: &Scene,
    profile: &FidelityProfile,
    bins: &ViewBins,
    far: f32,
    shadows: &mut GroundShadows,
    b: &Basis,
    i: usize,
    j: usize,
    h: usize,
    w: usize,
    ss: usize,
) -> Shaded {
    let mut acc = [0.0f32; 3];
    let (mut depth, mut label) = (f32::INFINITY, SKY_LABEL);
    let inv = 1.0 / ss as f32;
    for a in 0..ss {
        let v = 1.0 - 2.0 * (i as f32 + (a as f32 + 0.5) * inv) / h as f32;
        for c in 0..ss {
            let u = 2.0 * (j as f32 + (c as f32 + 0.5) * inv) / w as f32 - 1.0;
            let d = (b.forward + b.right * u + b.up * v).normalized();
            let s = shade_with(
                scene,
                profile,
                b.origin,
                d,
                Some((bins, None, far, &mut *shadows)),
            );
            let c = s.colour;
            acc = [acc[0] + c[0], acc[1] + c[1], acc[2] + c[2]];
            if s.depth < depth {
                (depth, label) = (s.depth, s.label);
            }
        }
    }
    let n = inv * inv;
    Shaded {
        colour: [acc[0] * n, acc[1] * n, acc[2] * n],
        depth,
        label,
    }
}

/// What one primary ray sees: its colour, and the depth and label of [`Planes`].
#[derive(Clone, Copy, Debug, PartialEq)]
struct Shaded {
    colour: [f32; 3],
    depth: f32,
    label: u8,
}

impl Shaded {
    /// A ray that meets nothing within the draw distance.
    #[inline(always)]
    fn sky(colour: [f32; 3]) -> Self {
        Self {
            colour,
            depth: DEPTH_FAR,
            label: SKY_LABEL,
        }
    }
}

/// Sky colour for a ray direction.
#[inline(always)]
fn sky(scene: &Scene, profile: &FidelityProfile, d: V3) -> [f32; 3] {
    let env = &scene.environment;
    if profile.sky_gradient {
        mix(env.sky_horizon, env.sky_zenith, d.z.clamp(0.0, 1.0).sqrt())
    } else {
        mix(env.sky_horizon, env.sky_zenith, 0.5)
    }
}

/// Colour seen along one ray (d unit length), tracing through the grid.
#[cfg(test)]
pub(crate) fn shade(scene: &Scene, profile: &FidelityProfile, o: V3, d: V3) -> [f32; 3] {
    shade_with(scene, profile, o, d, None).colour
}

/// What one ray sees (d unit length); primary rays use the frame's view bins (whose origin is
/// `o`) when given. The depth and label cost nothing where the caller drops them (inlined).
#[inline(always)]
fn shade_with(
    scene: &Scene,
    profile: &FidelityProfile,
    o: V3,
    d: V3,
    mut view: Option<(&ViewBins, Option<usize>, f32, &mut GroundShadows)>,
) -> Shaded {
    let env = &scene.environment;
    let above = o.z - env.ground_z;
    // Ground plane hit: the ray must move towards the plane from the side it starts on.
    let t_ground = if (above > 0.0 && d.z < -1e-9) || (above < 0.0 && d.z > 1e-9) {
        -above / d.z
    } else {
        f32::INFINITY
    };
    let draw = profile.draw_distance.max(1e-3);
    let t_max = t_ground.min(draw);
    let hit = match &view {
        Some((b, Some(bin), _, _)) => b.trace_bin(scene, d, t_max, *bin),
        Some((b, None, _, _)) => b.trace(scene, d, t_max, profile.max_detail),
        None => scene.trace(o, d, t_max, profile.max_detail, false),
    };
    let mut on_ground = false;
    let mut glow = 0.0;
    let mut label = GROUND_LABEL;
    let (t, albedo, n) = if let Some(h) = hit {
        let p = o + d * h.t;
        let prim = &scene.primitives()[h.primitive as usize];
        let mut n = normal(&prim.shape, h.part, p);
        if n.dot(d) > 0.0 {
            n = -n; // seen from inside: light the face towards the viewer
        }
        let mut albedo = prim.material.color;
        glow = prim.material.glow;
        label = prim.label;
        if profile.surface_patterns {
            albedo = pattern(&prim.shape, prim.material.pattern, h.part, p, albedo);
        }
        if profile.surface_noise && prim.material.pattern == Pattern::Plain {
            let k = 0.82 + 0.36 * value_noise(p.x * 2.3 + p.z * 1.7, p.y * 2.3 - p.z * 1.1, 77);
            albedo = [albedo[0] * k, albedo[1] * k, albedo[2] * k];
        }
        (h.t, albedo, n)
    } else if t_ground < draw {
        let p = o + d * t_ground;
        let albedo = if profile.ground_texture {
            let s = 1.0 / env.ground_texture_scale.max(1e-3);
            let m = 0.65 * value_noise(p.x * s, p.y * s, env.texture_seed)
                + 0.35 * value_noise(p.x * s * 5.0, p.y * s * 5.0, env.texture_seed ^ 0x5bd1);
            mix(env.ground_a, env.ground_b, m)
        } else {
            mix(env.ground_a, env.ground_b, 0.5)
        };
        let n = if above >= 0.0 {
            V3::new(0.0, 0.0, 1.0)
        } else {
            V3::new(0.0, 0.0, -1.0)
        };
        on_ground = above >= 0.0;
        (t_ground, albedo, n)
    } else if t_ground.is_finite() {
        // The ground beyond the draw distance: the horizon haze.
        return Shaded::sky(env.sky_horizon);
    } else {
        return Shaded::sky(sky(scene, profile, d));
    };
    let lit = match profile.shading {
        Shading::Flat => albedo,
        Shading::Lit => {
            let sun = scene.sun();
            let mut diffuse = n.dot(sun).max(0.0);
            if profile.shadows && diffuse > 0.0 && on_ground && view.is_some() {
                if let Some((_, _, far, cache)) = view.as_mut() {
                    let p = o + d * t;
                    diffuse *= cache.light(scene, p.x, p.y, SHADOW_BIAS, t > *far);
                }
            } else if profile.shadows && diffuse > 0.0 {
                let p = o + d * t + n * SHADOW_BIAS;
                if scene.in_shadow(p, profile.max_detail) {
                    diffuse = 0.0;
                }
            }
            let k = (AMBIENT + DIFFUSE * diffuse).max(glow);
            [albedo[0] * k, albedo[1] * k, albedo[2] * k]
        }
    };
    let colour = if profile.fog_density > 0.0 {
        let f = (-profile.fog_density * t).exp();
        mix(env.sky_horizon, lit, f)
    } else {
        lit
    };
    Shaded {
        colour,
        depth: t.min(DEPTH_FAR),
        label,
    }
}

/// Applies a material pattern at hit point `p`.
#[inline(always)]
fn pattern(shape: &Shape, pattern: Pattern, part: Part, p: V3, base: [f32; 3]) -> [f32; 3] {
    let (Pattern::CrossPatch { patch, cross }, Shape::Box { min, max }, Part::Face { axis, .. }) =
        (pattern, *shape, part)
    else {
        return base;
    };
    if axis == 2 {
        return base;
    }
    // Horizontal coordinate across the face: y on x-faces, x on y-faces.
    let h = axis as usize ^ 1;
    let ph = if h == 0 { p.x } else { p.y };
    let du = ph - 0.5 * (min[h] + max[h]);
    let dv = p.z - 0.5 * (min[2] + max[2]);
    let half = 0.2 * (max[h] - min[h]).min(max[2] - min[2]);
    let (au, av) = (du.abs(), dv.abs());
    if au > half || av > half {
        return base;
    }
    let arm = 0.28 * half;
    let reach = 0.8 * half;
    if (au < arm || av < arm) && au < reach && av < reach {
        cross
    } else {
        patch
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::hash32;
    use crate::primitive::{Material, Primitive, UNLABELLED};
    use crate::scene::Environment;
    use crate::test_scenes::push_random_shapes;

    fn env() -> Environment {
        Environment {
            ground_z: -1.0,
            ..Environment::default()
        }
    }

    fn cam(pitch: f32) -> Pinhole {
        Pinhole {
            position: [0.0, 0.0, 0.0],
            yaw: 0.0,
            pitch,
            fov_x_deg: 60.0,
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx2_variant_renders_the_same_bytes_as_the_portable_code() {
        if !cpu_has_avx2_variant_features() {
            eprintln!("skipped: this CPU lacks a feature of the AVX2 variant");
            return;
        }
        let mut scene = Scene::new(env(), 8.0);
        push_random_shapes(&mut scene, 400, 100.0, -1.0, 0.3, &mut 11);
        scene.build();
        let supersampled = FidelityProfile {
            supersample: 2,
            ..FidelityProfile::hf()
        };
        let profiles = [
            FidelityProfile::lf1(),
            FidelityProfile::lf2(),
            FidelityProfile::hf(),
            supersampled,
        ];
        let (h, w) = (24, 32);
        let (mut portable, mut avx2) = (vec![0u8; h * w * 3], vec![0u8; h * w * 3]);
        let (mut a, mut b) = (Renderer::new(), Renderer::new());
        let mut lit_pixels = 0;
        for c in 0..24u32 {
            let k = hash32(c + 5);
            let camera = Pinhole {
                position: [
                    (k % 160) as f32 - 80.0,
                    (hash32(k) % 160) as f32 - 80.0,
                    0.5 + (k % 37) as f32,
                ],
                yaw: (k % 628) as f32 * 0.01,
                // Level to straight down: the view bins and the grid fallback.
                pitch: -((k % 158) as f32) * 0.01,
                fov_x_deg: 70.0,
            };
            for p in &profiles {
                a.render_frame::<false>(&scene, &camera, p, h, w, &mut portable);
                // SAFETY: the CPU has every feature of the variant (checked above).
                unsafe { b.render_avx2::<false>(&scene, &camera, p, h, w, &mut avx2) };
                assert_eq!(portable, avx2, "camera {c}, profile {p:?}");
                lit_pixels += portable.iter().filter(|&&v| v > 0).count();
                let (mut pd, mut pl) = (vec![0.0f32; h * w], vec![0u8; h * w]);
                let (mut ad, mut al) = (vec![0.0f32; h * w], vec![0u8; h * w]);
                a.render_frame::<true>(&scene, &camera, p, h, w, &mut portable);
                a.write_planes(
                    p,
                    h,
                    w,
                    &mut Planes {
                        depth: Some(&mut pd),
                        labels: Some(&mut pl),
                    },
                );
                // SAFETY: as above.
                unsafe { b.render_avx2::<true>(&scene, &camera, p, h, w, &mut avx2) };
                b.write_planes(
                    p,
                    h,
                    w,
                    &mut Planes {
                        depth: Some(&mut ad),
                        labels: Some(&mut al),
                    },
                );
                assert_eq!(portable, avx2, "camera {c}, profile {p:?}, with planes");
                assert_eq!((pd, pl), (ad, al), "camera {c}, profile {p:?}: planes");
            }
        }
        assert!(lit_pixels > 0);
    }

    /// The unit direction of internal pixel (i, j)'s primary ray, in f64.
    fn ray(camera: &Pinhole, h: usize, w: usize, i: usize, j: usize) -> [f64; 3] {
        let b = camera.basis(h, w);
        let u = 2.0 * (j as f64 + 0.5) / w as f64 - 1.0;
        let v = 1.0 - 2.0 * (i as f64 + 0.5) / h as f64;
        let c = |f: f32, r: f32, up: f32| f as f64 + r as f64 * u + up as f64 * v;
        let d = [
            c(b.forward.x, b.right.x, b.up.x),
            c(b.forward.y, b.right.y, b.up.y),
            c(b.forward.z, b.right.z, b.up.z),
        ];
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        d.map(|x| x / n)
    }

    /// (depth, labels) of one frame at `profile`.
    fn planes(
        scene: &Scene,
        camera: &Pinhole,
        profile: &FidelityProfile,
        h: usize,
        w: usize,
    ) -> (Vec<f32>, Vec<u8>) {
        let mut rgb = vec![0u8; h * w * 3];
        let (mut depth, mut labels) = (vec![0.0f32; h * w], vec![0u8; h * w]);
        Renderer::new().render_planes(
            scene,
            camera,
            profile,
            h,
            w,
            &mut rgb,
            Planes {
                depth: Some(&mut depth),
                labels: Some(&mut labels),
            },
        );
        (depth, labels)
    }

    fn assert_relative(got: f32, want: f64, what: &str) {
        let err = (got as f64 - want).abs() / want;
        assert!(
            err <= 1e-4,
            "{what}: depth {got}, analytic {want} (relative error {err:e})"
        );
    }

    #[test]
    fn depth_is_the_analytic_distance_to_a_plane_a_box_and_a_cylinder() {
        const BOX: u8 = 7;
        const TRUNK: u8 = 9;
        let mut scene = Scene::new(env(), 4.0);
        // A box face at x = 5 (|y| < 2, |z| < 1) and a cylinder of radius 1 at (12, 6).
        scene.push(
            Primitive::always(
                Shape::Box {
                    min: [5.0, -2.0, -1.0],
                    max: [6.0, 2.0, 1.0],
                },
                Material::plain([0.8, 0.1, 0.1]),
            )
            .labelled(BOX),
        );
        scene.push(
            Primitive::always(
                Shape::Cylinder {
                    base: [12.0, 6.0, -1.0],
                    radius: 1.0,
                    height: 8.0,
                },
                Material::plain([0.4, 0.3, 0.2]),
            )
            .labelled(TRUNK),
        );
        scene.build();
        let (h, w) = (48, 64);
        let camera = Pinhole {
            fov_x_deg: 90.0,
            ..cam(-0.2)
        };
        let (depth, labels) = planes(&scene, &camera, &FidelityProfile::hf(), h, w);
        let mut seen = [0usize; 4];
        for i in 0..h {
            for j in 0..w {
                let d = ray(&camera, h, w, i, j);
                let (t, l) = (depth[i * w + j], labels[i * w + j]);
                let what = format!("pixel ({i}, {j}), label {l}");
                match l {
                    BOX => {
                        assert_relative(t, 5.0 / d[0], &what);
                        seen[0] += 1;
                    }
                    TRUNK => {
                        // |(t d_xy) − c|² = r²: the nearer root.
                        let (a, b) = (d[0] * d[0] + d[1] * d[1], d[0] * 12.0 + d[1] * 6.0);
                        let want =
                            (b - (b * b - a * (12.0f64 * 12.0 + 6.0 * 6.0 - 1.0)).sqrt()) / a;
                        assert_relative(t, want, &what);
                        seen[1] += 1;
                    }
                    GROUND_LABEL => {
                        // The ground plane 1 m below the camera.
                        assert_relative(t, 1.0 / -d[2], &what);
                        seen[2] += 1;
                    }
                    SKY_LABEL => {
                        assert_eq!(t, DEPTH_FAR, "{what}");
                        // Upwards, or the ground beyond the draw distance.
                        assert!(d[2] >= 0.0 || 1.0 / -d[2] > 300.0 * 0.999, "{what}");
                        seen[3] += 1;
                    }
                    other => panic!("{what}: unexpected label {other}"),
                }
            }
        }
        assert!(seen.iter().all(|&n| n > 20), "pixels per label {seen:?}");
    }

    #[test]
    fn planes_leave_the_rgb_image_unchanged_and_are_upsampled_by_nearest_neighbour() {
        let mut scene = Scene::new(env(), 8.0);
        push_random_shapes(&mut scene, 300, 80.0, -1.0, 0.3, &mut 5);
        scene.build();
        let camera = Pinhole {
            position: [-40.0, 3.0, 6.0],
            yaw: 0.1,
            pitch: -0.35,
            fov_x_deg: 70.0,
        };
        let (h, w) = (40, 56);
        for profile in [
            FidelityProfile::lf1(),
            FidelityProfile::lf2(),
            FidelityProfile::hf(),
        ] {
            let (mut plain, mut with) = (vec![0u8; h * w * 3], vec![0u8; h * w * 3]);
            Renderer::new().render(&scene, &camera, &profile, h, w, &mut plain);
            let mut depth = vec![0.0f32; h * w];
            Renderer::new().render_planes(
                &scene,
                &camera,
                &profile,
                h,
                w,
                &mut with,
                Planes {
                    depth: Some(&mut depth),
                    labels: None,
                },
            );
            assert_eq!(plain, with, "{profile:?}");
            // The internal frame rendered at full resolution, then resized by nearest neighbour.
            let (ih, iw) = profile.internal_size(h, w);
            let full = FidelityProfile {
                resolution_scale: 1.0,
                ..profile
            };
            let (small_depth, small_labels) = planes(&scene, &camera, &full, ih, iw);
            let (_, labels) = planes(&scene, &camera, &profile, h, w);
            for i in 0..h {
                for j in 0..w {
                    let k = (i * ih / h).min(ih - 1) * iw + (j * iw / w).min(iw - 1);
                    assert_eq!(depth[i * w + j], small_depth[k], "({i}, {j}) {profile:?}");
                    assert_eq!(labels[i * w + j], small_labels[k], "({i}, {j}) {profile:?}");
                }
            }
            assert!(labels.contains(&UNLABELLED) && labels.contains(&GROUND_LABEL));
        }
    }

    #[test]
    fn a_supersampled_pixel_takes_the_nearest_of_its_sub_rays() {
        let mut scene = Scene::new(env(), 4.0);
        scene.build();
        let camera = cam(-0.5);
        let profile = FidelityProfile {
            supersample: 2,
            ..FidelityProfile::hf()
        };
        let (h, w) = (6, 8);
        let (depth, _) = planes(&scene, &camera, &profile, h, w);
        let fine = planes(&scene, &camera, &FidelityProfile::hf(), 2 * h, 2 * w).0;
        for i in 0..h {
            for j in 0..w {
                let subs = [(0, 0), (0, 1), (1, 0), (1, 1)]
                    .map(|(a, c)| fine[(2 * i + a) * 2 * w + 2 * j + c]);
                let nearest = subs.iter().copied().fold(f32::INFINITY, f32::min);
                assert_relative(depth[i * w + j], nearest as f64, &format!("({i}, {j})"));
            }
        }
    }

    #[test]
    fn empty_scene_shows_sky_above_and_ground_below() {
        let mut scene = Scene::new(env(), 4.0);
        scene.build();
        let p = FidelityProfile::lf1();
        let mut out = vec![0u8; 16 * 16 * 3];
        Renderer::new().render(&scene, &cam(0.0), &p, 16, 16, &mut out);
        let e = env();
        let sky = quantize(mix(e.sky_horizon, e.sky_zenith, 0.5));
        let ground = quantize(mix(e.ground_a, e.ground_b, 0.5));
        assert_eq!(&out[0..3], &sky);
        let last = out.len() - 3;
        assert_eq!(&out[last..], &ground);
    }

    #[test]
    fn flat_shading_shows_the_albedo_and_lit_shading_darkens_faces_away_from_the_sun() {
        let mut scene = Scene::new(
            Environment {
                sun_direction: [0.0, 0.0, 1.0],
                ..env()
            },
            4.0,
        );
        let red = [0.8, 0.1, 0.1];
        scene.push(Primitive::always(
            Shape::Box {
                min: [5.0, -2.0, -1.0],
                max: [6.0, 2.0, 1.0],
            },
            Material::plain(red),
        ));
        scene.build();
        let d = V3::new(1.0, 0.0, 0.0);
        let flat = shade(&scene, &FidelityProfile::lf1(), V3::default(), d);
        assert_eq!(flat, red);
        // The face looks along −x, the sun is straight up: ambient only.
        let lit = FidelityProfile {
            fog_density: 0.0,
            surface_noise: false,
            ..FidelityProfile::hf()
        };
        let c = shade(&scene, &lit, V3::default(), d);
        for k in 0..3 {
            assert!((c[k] - red[k] * AMBIENT).abs() < 1e-5);
        }
        // A glowing (high-visibility) material keeps glow × its albedo in the shade.
        for (glow, want) in [(1.0, 1.0), (0.8, 0.8), (0.2, AMBIENT)] {
            let mut s = scene.clone();
            s.clear();
            s.push(Primitive::always(
                Shape::Box {
                    min: [5.0, -2.0, -1.0],
                    max: [6.0, 2.0, 1.0],
                },
                Material {
                    glow,
                    ..Material::plain(red)
                },
            ));
            s.build();
            let c = shade(&s, &lit, V3::default(), d);
            for k in 0..3 {
                assert!((c[k] - red[k] * want).abs() < 1e-5, "glow {glow}: {c:?}");
            }
        }
    }

    #[test]
    fn shadow_rays_darken_the_ground_under_an_object() {
        let mut scene = Scene::new(
            Environment {
                sun_direction: [0.0, 0.0, 1.0],
                ..env()
            },
            4.0,
        );
        scene.push(Primitive::always(
            Shape::Box {
                min: [8.0, -2.0, 3.0],
                max: [12.0, 2.0, 4.0],
            },
            Material::plain([0.5; 3]),
        ));
        scene.build();
        let p = FidelityProfile {
            fog_density: 0.0,
            ground_texture: false,
            ..FidelityProfile::hf()
        };
        let no_shadow = FidelityProfile {
            shadows: false,
            ..p
        };
        // Looking down at (10, 0, −1) from the origin: under the box.
        let d = V3::new(10.0, 0.0, -1.0).normalized();
        let g = mix(env().ground_a, env().ground_b, 0.5);
        let s = shade(&scene, &p, V3::default(), d);
        let n = shade(&scene, &no_shadow, V3::default(), d);
        assert!((s[1] - g[1] * AMBIENT).abs() < 1e-5);
        assert!((n[1] - g[1] * (AMBIENT + DIFFUSE)).abs() < 1e-5);
    }

    #[test]
    fn cross_patch_is_drawn_on_vertical_faces_only_when_enabled() {
        let shape = Shape::Box {
            min: [0.0, -0.5, 0.0],
            max: [0.2, 0.5, 1.0],
        };
        let pat = Pattern::CrossPatch {
            patch: [1.0; 3],
            cross: [1.0, 0.0, 0.0],
        };
        let face = Part::Face {
            axis: 0,
            max_side: false,
        };
        let base = [0.5; 3];
        // Centre of the face: the cross.
        assert_eq!(
            pattern(&shape, pat, face, V3::new(0.0, 0.0, 0.5), base),
            [1.0, 0.0, 0.0]
        );
        // The patch's half side is 0.2 × the face's smaller side (1.0 here), the cross's arms
        // 0.28 × that wide. Inside the patch, off the arms: the patch colour; beyond: the base.
        assert_eq!(
            pattern(&shape, pat, face, V3::new(0.0, 0.12, 0.62), base),
            [1.0; 3]
        );
        assert_eq!(
            pattern(&shape, pat, face, V3::new(0.0, 0.25, 0.5), base),
            base
        );
        // Near the edge: the base colour.
        assert_eq!(
            pattern(&shape, pat, face, V3::new(0.0, 0.48, 0.5), base),
            base
        );
        // Top face: base.
        let top = Part::Face {
            axis: 2,
            max_side: true,
        };
        assert_eq!(
            pattern(&shape, pat, top, V3::new(0.1, 0.0, 1.0), base),
            base
        );
    }

    #[test]
    fn all_upsampling_paths_fill_the_whole_buffer_with_the_same_uniform_colour() {
        let mut scene = Scene::new(env(), 4.0);
        scene.build();
        let mut r = Renderer::new();
        // Looking straight up: every pixel is sky near the zenith; with a flat sky all are equal.
        for p in [
            FidelityProfile {
                sky_gradient: false,
                ..FidelityProfile::lf1()
            },
            FidelityProfile {
                sky_gradient: false,
                ..FidelityProfile::lf2()
            },
            FidelityProfile {
                sky_gradient: false,
                supersample: 2,
                ..FidelityProfile::hf()
            },
        ] {
            let mut out = vec![7u8; 10 * 13 * 3];
            r.render(&scene, &cam(1.5), &p, 10, 13, &mut out);
            let first = [out[0], out[1], out[2]];
            assert!(out.chunks(3).all(|c| c == first), "{p:?}");
            assert_ne!(first, [7, 7, 7]);
        }
    }
}
