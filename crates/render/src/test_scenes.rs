//! Random forest-like test scenes shared by the unit tests of the acceleration structures
//! (`view.rs`, `sun.rs`): cones, cylinders, spheres and boxes from a hash stream, so each test
//! compares its fast path against plain grid traces on the same kind of clutter.

use crate::math::hash32;
use crate::primitive::{Material, Primitive, Shape};
use crate::scene::Scene;

/// Push `count` shapes scattered over `[-half_extent, half_extent)²` (multiples of 0.1) standing
/// on `ground_z`, each at least `min_size` across, cycling through the four shape kinds and the
/// three detail levels. `k` is the hash state, advanced as the shapes are drawn, so a test can
/// go on drawing from the same stream.
pub(crate) fn push_random_shapes(
    s: &mut Scene,
    count: usize,
    half_extent: f32,
    ground_z: f32,
    min_size: f32,
    k: &mut u32,
) {
    let mut r = |m: u32| {
        *k = hash32(*k);
        (*k % m) as f32
    };
    let span = (half_extent * 20.0) as u32;
    for i in 0..count {
        let (x, y) = (r(span) * 0.1 - half_extent, r(span) * 0.1 - half_extent);
        let size = min_size + r(30) * 0.1;
        let shape = match i % 4 {
            0 => Shape::Cone {
                base: [x, y, r(30) * 0.1],
                radius: size,
                height: 2.0 + r(50) * 0.1,
            },
            1 => Shape::Cylinder {
                base: [x, y, ground_z],
                radius: size * 0.3,
                height: 1.0 + r(40) * 0.1,
            },
            2 => Shape::Sphere {
                center: [x, y, r(60) * 0.1],
                radius: size,
            },
            _ => Shape::Box {
                min: [x, y, ground_z],
                max: [x + size, y + 2.0 * size, ground_z + size],
            },
        };
        let mut p = Primitive::always(shape, Material::plain([0.5; 3]));
        p.detail = ((i % 3) as u8, 2);
        s.push(p);
    }
}
