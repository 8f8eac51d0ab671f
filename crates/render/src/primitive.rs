//! Scene primitives and their ray intersections: spheres, vertical cylinders, vertical cones and
//! axis-aligned boxes, each with a material and a level-of-detail range.
//!
//! Intersections return only the entering distance and which part was hit; normals are computed
//! afterwards for the single nearest hit. Every routine is total: degenerate rays (parallel to a
//! surface, starting inside a shape) give `None` or a finite hit, never NaN.

use crate::math::V3;
use serde::{Deserialize, Serialize};

/// Rays must travel at least this far before a hit counts (avoids self-intersection acne).
pub const T_EPS: f32 = 1e-3;

/// The geometric shape of a primitive. Cylinders and cones stand on `base` with their axis +z.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    Sphere {
        center: [f32; 3],
        radius: f32,
    },
    /// Vertical cylinder from `base.z` to `base.z + height`.
    Cylinder {
        base: [f32; 3],
        radius: f32,
        height: f32,
    },
    /// Vertical cone with its disc at `base.z` and its apex at `base.z + height`.
    Cone {
        base: [f32; 3],
        radius: f32,
        height: f32,
    },
    /// Axis-aligned box.
    Box {
        min: [f32; 3],
        max: [f32; 3],
    },
}

/// How a surface is coloured beyond its base colour.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Pattern {
    /// Base colour only.
    Plain,
    /// On the four vertical faces of a box: a centred square patch of `patch` colour carrying a
    /// cross of `cross` colour (a Red Cross emblem on a vest). Drawn only when the fidelity
    /// profile enables surface patterns; other shapes ignore it.
    CrossPatch { patch: [f32; 3], cross: [f32; 3] },
}

/// Surface appearance: linear RGB albedo in [0, 1], an optional pattern, and how bright the
/// surface stays out of the sun.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    pub color: [f32; 3],
    pub pattern: Pattern,
    /// Lit shading never makes the surface darker than `glow` × its albedo, in [0, 1]: 0 for
    /// ordinary surfaces, 1 for a fluorescent, retroreflective high-visibility fabric that
    /// looks as bright in shade as in full sun. Flat shading shows the albedo anyway.
    #[serde(default)]
    pub glow: f32,
}

impl Material {
    pub const fn plain(color: [f32; 3]) -> Self {
        Self {
            color,
            pattern: Pattern::Plain,
            glow: 0.0,
        }
    }
}

/// The label of a primitive nobody labelled ([`Primitive::always`]'s default): distinct from
/// the renderer's own [`SKY_LABEL`](crate::SKY_LABEL) and [`GROUND_LABEL`](crate::GROUND_LABEL).
pub const UNLABELLED: u8 = u8::MAX;

/// One drawable object. It is drawn by profiles whose `max_detail` lies in `detail.0..=detail.1`,
/// so a scene can hold a crude stand-in for low fidelity and a richer replacement for high.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Primitive {
    pub shape: Shape,
    pub material: Material,
    /// Inclusive range of profile detail levels that draw this primitive.
    pub detail: (u8, u8),
    /// What the caller says this primitive is, written per pixel by
    /// [`Renderer::render_planes`](crate::Renderer::render_planes) (a segmentation class); it
    /// changes nothing in the RGB image. Default [`UNLABELLED`].
    #[serde(default = "unlabelled")]
    pub label: u8,
}

fn unlabelled() -> u8 {
    UNLABELLED
}

impl Primitive {
    /// A primitive drawn at every detail level, [`UNLABELLED`].
    pub const fn always(shape: Shape, material: Material) -> Self {
        Self {
            shape,
            material,
            detail: (0, u8::MAX),
            label: UNLABELLED,
        }
    }

    /// This primitive with segmentation label `label`.
    pub const fn labelled(mut self, label: u8) -> Self {
        self.label = label;
        self
    }

    /// Axis-aligned bounds `(min, max)`.
    pub fn bounds(&self) -> (V3, V3) {
        match self.shape {
            Shape::Sphere { center, radius } => {
                let c = V3::from_array(center);
                let r = V3::new(radius, radius, radius);
                (c - r, c + r)
            }
            Shape::Cylinder {
                base,
                radius,
                height,
            }
            | Shape::Cone {
                base,
                radius,
                height,
            } => {
                let b = V3::from_array(base);
                (
                    V3::new(b.x - radius, b.y - radius, b.z),
                    V3::new(b.x + radius, b.y + radius, b.z + height),
                )
            }
            Shape::Box { min, max } => (V3::from_array(min), V3::from_array(max)),
        }
    }

    /// Whether the shape's parameters are finite and non-degenerate.
    pub fn is_valid(&self) -> bool {
        let (lo, hi) = self.bounds();
        lo.is_finite() && hi.is_finite() && lo.x < hi.x && lo.y < hi.y && lo.z < hi.z
    }
}

/// Part of a shape that a ray hit, for the normal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    Side,
    Top,
    Bottom,
    /// Box face: axis 0..3 and whether it is the face at the max end.
    Face {
        axis: u8,
        max_side: bool,
    },
}

/// Solve `a t² + b t + c = 0`; roots ascending. Handles `a ≈ 0` as a linear equation.
#[inline(always)]
fn quadratic(a: f32, b: f32, c: f32) -> Option<(f32, f32)> {
    if a.abs() < 1e-9 {
        if b.abs() < 1e-12 {
            return None;
        }
        let t = -c / b;
        return Some((t, t));
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    // Numerically stable form.
    let q = if b < 0.0 {
        -0.5 * (b - s)
    } else {
        -0.5 * (b + s)
    };
    let t0 = q / a;
    let t1 = if q.abs() > 1e-30 { c / q } else { t0 };
    Some(if t0 <= t1 { (t0, t1) } else { (t1, t0) })
}

/// Nearest hit of the ray `o + t d` with `shape` for `T_EPS < t < t_max`.
#[inline(always)]
pub fn intersect(shape: &Shape, o: V3, d: V3, t_max: f32) -> Option<(f32, Part)> {
    match *shape {
        Shape::Sphere { center, radius } => {
            let oc = o - V3::from_array(center);
            let b = oc.dot(d);
            let c = oc.dot(oc) - radius * radius;
            let disc = b * b - c;
            if disc < 0.0 {
                return None;
            }
            let s = disc.sqrt();
            let t0 = -b - s;
            let t = if t0 > T_EPS { t0 } else { -b + s };
            (t > T_EPS && t < t_max).then_some((t, Part::Side))
        }
        Shape::Cylinder {
            base,
            radius,
            height,
        } => {
            let (ox, oy) = (o.x - base[0], o.y - base[1]);
            let (z0, z1) = (base[2], base[2] + height);
            let r2 = radius * radius;
            let mut best = t_max;
            let mut part = None;
            let a = d.x * d.x + d.y * d.y;
            if a > 1e-12 {
                let b = 2.0 * (ox * d.x + oy * d.y);
                let c = ox * ox + oy * oy - r2;
                let disc = b * b - 4.0 * a * c;
                if disc >= 0.0 {
                    let s = disc.sqrt();
                    let inv = 0.5 / a;
                    for t in [(-b - s) * inv, (-b + s) * inv] {
                        if t > T_EPS && t < best {
                            let z = o.z + t * d.z;
                            if z >= z0 && z <= z1 {
                                best = t;
                                part = Some(Part::Side);
                                break;
                            }
                        }
                    }
                }
            }
            if d.z.abs() > 1e-12 {
                for (zc, p) in [(z1, Part::Top), (z0, Part::Bottom)] {
                    let t = (zc - o.z) / d.z;
                    if t > T_EPS && t < best {
                        let (x, y) = (ox + t * d.x, oy + t * d.y);
                        if x * x + y * y <= r2 {
                            best = t;
                            part = Some(p);
                        }
                    }
                }
            }
            part.map(|p| (best, p))
        }
        Shape::Cone {
            base,
            radius,
            height,
        } => {
            let (ox, oy) = (o.x - base[0], o.y - base[1]);
            let z0 = base[2];
            let apex = z0 + height;
            let k = radius / height;
            let k2 = k * k;
            let wa = apex - o.z; // height below the apex at t = 0
            let a = d.x * d.x + d.y * d.y - k2 * d.z * d.z;
            let b = 2.0 * (ox * d.x + oy * d.y + k2 * wa * d.z);
            let c = ox * ox + oy * oy - k2 * wa * wa;
            let mut best = t_max;
            let mut part = None;
            if let Some((t0, t1)) = quadratic(a, b, c) {
                for t in [t0, t1] {
                    if t > T_EPS && t < best {
                        let z = o.z + t * d.z;
                        if z >= z0 && z <= apex {
                            best = t;
                            part = Some(Part::Side);
                            break;
                        }
                    }
                }
            }
            if d.z.abs() > 1e-12 {
                let t = (z0 - o.z) / d.z;
                if t > T_EPS && t < best {
                    let (x, y) = (ox + t * d.x, oy + t * d.y);
                    if x * x + y * y <= radius * radius {
                        best = t;
                        part = Some(Part::Bottom);
                    }
                }
            }
            part.map(|p| (best, p))
        }
        Shape::Box { min, max } => {
            let o3 = [o.x, o.y, o.z];
            let d3 = [d.x, d.y, d.z];
            let mut t_near = f32::NEG_INFINITY;
            let mut t_far = f32::INFINITY;
            let mut near_axis = 0u8;
            let mut near_max = false;
            let mut far_axis = 0u8;
            let mut far_max = false;
            for axis in 0..3 {
                if d3[axis].abs() < 1e-12 {
                    if o3[axis] < min[axis] || o3[axis] > max[axis] {
                        return None;
                    }
                    continue;
                }
                let inv = 1.0 / d3[axis];
                let mut ta = (min[axis] - o3[axis]) * inv;
                let mut tb = (max[axis] - o3[axis]) * inv;
                // Entering through the min face when moving +, the max face when moving −.
                let mut enter_max = false;
                if ta > tb {
                    std::mem::swap(&mut ta, &mut tb);
                    enter_max = true;
                }
                if ta > t_near {
                    t_near = ta;
                    near_axis = axis as u8;
                    near_max = enter_max;
                }
                if tb < t_far {
                    t_far = tb;
                    far_axis = axis as u8;
                    far_max = !enter_max;
                }
            }
            if t_near > t_far {
                return None;
            }
            if t_near > T_EPS && t_near < t_max {
                Some((
                    t_near,
                    Part::Face {
                        axis: near_axis,
                        max_side: near_max,
                    },
                ))
            } else if t_near <= T_EPS && t_far > T_EPS && t_far < t_max {
                // Inside the box: the exit face, seen from within.
                Some((
                    t_far,
                    Part::Face {
                        axis: far_axis,
                        max_side: far_max,
                    },
                ))
            } else {
                None
            }
        }
    }
}

/// Outward unit normal of `shape` at hit point `p` on `part`.
#[inline(always)]
pub fn normal(shape: &Shape, part: Part, p: V3) -> V3 {
    match (*shape, part) {
        (_, Part::Top) => V3::new(0.0, 0.0, 1.0),
        (_, Part::Bottom) => V3::new(0.0, 0.0, -1.0),
        (_, Part::Face { axis, max_side }) => {
            let s = if max_side { 1.0 } else { -1.0 };
            match axis {
                0 => V3::new(s, 0.0, 0.0),
                1 => V3::new(0.0, s, 0.0),
                _ => V3::new(0.0, 0.0, s),
            }
        }
        (Shape::Sphere { center, .. }, _) => (p - V3::from_array(center)).normalized(),
        (Shape::Cylinder { base, .. }, _) => {
            V3::new(p.x - base[0], p.y - base[1], 0.0).normalized()
        }
        (
            Shape::Cone {
                base,
                radius,
                height,
            },
            _,
        ) => {
            let (x, y) = (p.x - base[0], p.y - base[1]);
            let r = (x * x + y * y).sqrt().max(1e-6);
            V3::new(x / r, y / r, radius / height).normalized()
        }
        (Shape::Box { .. }, Part::Side) => V3::new(0.0, 0.0, 1.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const X: V3 = V3::new(1.0, 0.0, 0.0);

    #[test]
    fn sphere_hit_distance_is_centre_distance_minus_radius() {
        let s = Shape::Sphere {
            center: [10.0, 0.0, 0.0],
            radius: 2.0,
        };
        let (t, _) = intersect(&s, V3::default(), X, 100.0).unwrap();
        assert!((t - 8.0).abs() < 1e-4);
        assert!(intersect(&s, V3::default(), -X, 100.0).is_none());
        assert!(
            intersect(&s, V3::default(), X, 5.0).is_none(),
            "beyond t_max"
        );
        let n = normal(&s, Part::Side, V3::new(8.0, 0.0, 0.0));
        assert!((n.x + 1.0).abs() < 1e-6);
    }

    #[test]
    fn cylinder_side_and_cap_hits() {
        let c = Shape::Cylinder {
            base: [5.0, 0.0, -1.0],
            radius: 1.0,
            height: 2.0,
        };
        let (t, part) = intersect(&c, V3::default(), X, 100.0).unwrap();
        assert!((t - 4.0).abs() < 1e-4 && part == Part::Side);
        // Straight down onto the top cap from above.
        let (t, part) =
            intersect(&c, V3::new(5.0, 0.0, 3.0), V3::new(0.0, 0.0, -1.0), 100.0).unwrap();
        assert!((t - 2.0).abs() < 1e-4 && part == Part::Top);
        // Passing above the cylinder misses.
        assert!(intersect(&c, V3::new(0.0, 0.0, 1.5), X, 100.0).is_none());
    }

    #[test]
    fn cone_is_narrower_at_the_top() {
        // Radius 2 at z = 0, apex at z = 4: at z = 2 the radius is 1.
        let c = Shape::Cone {
            base: [10.0, 0.0, 0.0],
            radius: 2.0,
            height: 4.0,
        };
        let (t, part) = intersect(&c, V3::new(0.0, 0.0, 2.0), X, 100.0).unwrap();
        assert!((t - 9.0).abs() < 1e-3 && part == Part::Side, "t = {t}");
        let (t, _) = intersect(&c, V3::new(0.0, 0.0, 0.5), X, 100.0).unwrap();
        assert!((t - 8.25).abs() < 1e-3, "t = {t}");
        assert!(intersect(&c, V3::new(0.0, 0.0, 4.5), X, 100.0).is_none());
        let n = normal(&c, Part::Side, V3::new(9.0, 0.0, 2.0));
        assert!(n.x < 0.0 && n.z > 0.0);
    }

    #[test]
    fn box_reports_the_entered_face() {
        let b = Shape::Box {
            min: [4.0, -1.0, -1.0],
            max: [6.0, 1.0, 1.0],
        };
        let (t, part) = intersect(&b, V3::default(), X, 100.0).unwrap();
        assert!((t - 4.0).abs() < 1e-5);
        assert_eq!(
            part,
            Part::Face {
                axis: 0,
                max_side: false
            }
        );
        let (t, part) = intersect(&b, V3::new(10.0, 0.0, 0.0), -X, 100.0).unwrap();
        assert!((t - 4.0).abs() < 1e-5);
        assert_eq!(
            part,
            Part::Face {
                axis: 0,
                max_side: true
            }
        );
        assert!(intersect(&b, V3::new(0.0, 2.0, 0.0), X, 100.0).is_none());
    }

    #[test]
    fn degenerate_rays_do_not_produce_nan() {
        let shapes = [
            Shape::Sphere {
                center: [0.0, 0.0, 0.0],
                radius: 1.0,
            },
            Shape::Cylinder {
                base: [0.0, 0.0, -1.0],
                radius: 1.0,
                height: 2.0,
            },
            Shape::Cone {
                base: [0.0, 0.0, -1.0],
                radius: 1.0,
                height: 2.0,
            },
            Shape::Box {
                min: [-1.0; 3],
                max: [1.0; 3],
            },
        ];
        let dirs = [V3::new(0.0, 0.0, 1.0), V3::new(0.0, 0.0, -1.0), X];
        for s in &shapes {
            for &d in &dirs {
                // From the centre (inside) and from exactly on the axis above.
                for o in [
                    V3::default(),
                    V3::new(0.0, 0.0, 5.0),
                    V3::new(0.0, 1.0, 1.0),
                ] {
                    if let Some((t, part)) = intersect(s, o, d, 1e9) {
                        assert!(t.is_finite() && t > 0.0);
                        assert!(normal(s, part, o + d * t).is_finite());
                    }
                }
            }
        }
    }
}
