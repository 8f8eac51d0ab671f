//! ficl-render: a small deterministic CPU ray caster for wide, flat outdoor scenes.
//!
//! It draws a [`Scene`] (sky, ground plane, sun and primitives — spheres, vertical cylinders and
//! cones, boxes) seen by a [`Pinhole`] camera at a [`FidelityProfile`] into a caller-owned RGB u8
//! buffer — and, on request ([`Renderer::render_planes`]), a depth plane and a plane of the
//! labels the caller gave its primitives (a segmentation), from the same rays. It knows nothing
//! about drones or what the scene means, does no IO, and is pure: the same scene, camera and
//! profile give byte-identical images.
//!
//! ```
//! use ficl_render::{Environment, FidelityProfile, Material, Pinhole, Primitive, Renderer, Scene, Shape};
//!
//! let mut scene = Scene::new(Environment::default(), 8.0);
//! scene.push(Primitive::always(
//!     Shape::Cone { base: [20.0, 0.0, 0.0], radius: 2.0, height: 6.0 },
//!     Material::plain([0.1, 0.4, 0.1]),
//! ));
//! scene.build();
//! let camera = Pinhole { position: [0.0, 0.0, 1.5], yaw: 0.0, pitch: 0.0, fov_x_deg: 60.0 };
//! let mut image = vec![0u8; 32 * 32 * 3];
//! Renderer::new().render(&scene, &camera, &FidelityProfile::hf(), 32, 32, &mut image);
//! ```
//!
//! Performance comes from a per-frame index of the primitives in front of the camera for primary
//! rays (bins over the horizontal view tangent, near to far, see `view.rs`), a two-level uniform
//! 2D grid over the ground plane (cells, and blocks of 8 × 8 cells with their height ranges)
//! traversed with a DDA (generic rays), an orthographic index of the primitives as seen from the
//! sun for shadow rays (`sun.rs`, built with the scene), a lazily filled ground shadow map kept
//! while the scene is unchanged (`shadow.rs`), tight bounding circles tested before each exact intersection, the
//! ray's clipping to the primitives' height range, draw distance, and reduced internal
//! resolution at low fidelity. Rendering allocates nothing after the first frame of a given
//! size (the shadow map: after the first frame of a scene). On x86-64 CPUs with AVX2 and FMA the
//! frame runs as a copy of the same code compiled for them, chosen at run time, with the same
//! bytes out (set `FICL_RENDER_PORTABLE=1` to run the portable copy, e.g. to time both in one
//! binary). `ficl bench render` measures it.
//!
//! Modules, in the order a frame uses them: [`math`] (the `f32` 3-vector), [`primitive`] (the
//! shapes, materials and their ray intersections), [`scene`] (sky, ground, sun and the
//! primitives on a 2D grid, traversed by DDA), [`pinhole`] (the camera), [`profile`] (the
//! quality knobs of a fidelity level), [`render`] (the `Renderer`: rays per internal pixel,
//! shading, resizing into the caller's buffer); behind it `view` (the per-frame index for
//! primary rays), `sun` (the sun's-eye index for shadow rays) and `shadow` (the lazily filled
//! ground shadow map); `test_scenes` (tests only: random cluttered scenes the fast paths are
//! checked against plain grid traces on).

pub mod math;
pub mod pinhole;
pub mod primitive;
pub mod profile;
pub mod render;
pub mod scene;
mod shadow;
mod sun;
#[cfg(test)]
mod test_scenes;
mod view;

pub use pinhole::Pinhole;
pub use primitive::{Material, Pattern, Primitive, Shape, UNLABELLED};
pub use profile::{FidelityProfile, ProfileError, Shading, Upsample};
pub use render::{Planes, Renderer, DEPTH_FAR, GROUND_LABEL, SKY_LABEL};
pub use scene::{Environment, Scene};
