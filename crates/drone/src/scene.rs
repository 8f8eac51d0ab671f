//! The scenario's world: a forested plain built procedurally from the episode seed, with the
//! crisis worker in a Red Cross vest standing at the goal. Geometry only; drawing is ficl-render's.
//!
//! **Ground height (ours).** The ground plane lies at `z = ground_z` (default −1.5) below the
//! drone's start height `z = 0`, and the worker stands on it, so the goal point `z = 0` lies in
//! the worker's vest, at chest height: the drone starts hovering at head height and reaching the
//! goal means reaching the worker. Trees keep a clearing around the worker and the start.
//!
//! Levels of detail (the `detail` range of each primitive, chosen by the fidelity profile's
//! `max_detail`): 0 draws trees as trunk + one crown; 1 adds bushes and rocks; 2 splits crowns into
//! two tiers and adds saplings. The worker is drawn at every level. The layout uses its own
//! SplitMix64 stream, so a seed gives the same forest on every platform.

use ficl_render::{Environment, Material, Pattern, Primitive, Scene, Shape};
use serde::{Deserialize, Serialize};

use crate::config::ConfigError;

/// The forest's segmentation classes: the label each primitive carries, written per pixel in
/// the `segmentation` plane (`drone.observations`). Sky and ground are the renderer's own.
pub mod class {
    /// Nothing within the level's draw distance (sky, or the ground beyond it as haze).
    pub const SKY: u8 = ficl_render::SKY_LABEL;
    /// The ground plane.
    pub const GROUND: u8 = ficl_render::GROUND_LABEL;
    /// A tree's trunk.
    pub const TRUNK: u8 = 2;
    /// A tree's crown (every tier and lobe).
    pub const CANOPY: u8 = 3;
    /// The crisis worker: trousers, vest, sleeves and head.
    pub const WORKER: u8 = 4;
    /// The worker's signal panel on the ground.
    pub const SIGNAL_PANEL: u8 = 5;
    /// Bushes, rocks and saplings.
    pub const UNDERGROWTH: u8 = 6;
}

/// Every segmentation class as `(id, name)`, ids `0..7` in order (the table Python exports).
pub const SEGMENTATION_CLASSES: [(u8, &str); 7] = [
    (class::SKY, "sky"),
    (class::GROUND, "ground"),
    (class::TRUNK, "trunk"),
    (class::CANOPY, "canopy"),
    (class::WORKER, "worker"),
    (class::SIGNAL_PANEL, "signal_panel"),
    (class::UNDERGROWTH, "undergrowth"),
];

/// How the forest is laid out. Embedded as `[render.forest]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForestConfig {
    /// Height of the ground plane relative to the start/goal height z = 0, m (default −1.5; ours).
    pub ground_z: f32,
    /// Trees are placed on a jittered grid of this spacing, m (default 12).
    pub tree_spacing: f32,
    /// Probability that a grid cell holds a tree, in [0, 1] (default 0.85).
    pub tree_probability: f32,
    /// Bushes/rocks per tree cell on average, ≥ 0 (default 0.6; detail ≥ 1).
    pub undergrowth_per_cell: f32,
    /// No tree trunk closer than this to the worker, m (default 6).
    pub worker_clearing: f32,
    /// No tree trunk closer than this to the start (origin), m (default 5).
    pub start_clearing: f32,
    /// The forest spans x ∈ [−margin_behind, goal_x + margin_ahead] and |y − goal_y| ≤ half_width, m
    /// (defaults 80, 120, 160). Beyond it the plain is empty.
    pub margin_behind: f32,
    pub margin_ahead: f32,
    pub half_width: f32,
    /// Edge of the renderer's acceleration-grid cells, m (default 8; a speed knob, no visual
    /// effect).
    pub grid_cell: f32,
    /// Side of a square signal panel in the vest's red laid on the ground under the worker, m
    /// (default 0: none; ours). Ground-to-air marker panels are how a worker is seen from the
    /// air: the vest alone covers ~0.3 m² and shows 2 pixels of a 64 × 64 frame only within
    /// ~25 m. It belongs to the worker: the worker-removed condition removes it too.
    #[serde(skip_serializing_if = "is_zero")]
    pub signal_panel: f32,
}

fn is_zero(v: &f32) -> bool {
    *v == 0.0
}

impl Default for ForestConfig {
    fn default() -> Self {
        Self {
            ground_z: -1.5,
            tree_spacing: 12.0,
            tree_probability: 0.85,
            undergrowth_per_cell: 0.6,
            worker_clearing: 6.0,
            start_clearing: 5.0,
            margin_behind: 80.0,
            margin_ahead: 120.0,
            half_width: 160.0,
            grid_cell: 8.0,
            signal_panel: 0.0,
        }
    }
}

impl ForestConfig {
    /// Range checks; `path` is the table path (e.g. `render.forest`).
    pub fn validate(&self, path: &str) -> Result<(), ConfigError> {
        let bad = |field: &str, allowed: &str, got: f32| {
            Err(ConfigError::new(
                format!("{path}.{field}"),
                format!("must be {allowed} (got {got})"),
            ))
        };
        if !self.ground_z.is_finite() || self.ground_z > -0.1 || self.ground_z < -100.0 {
            return bad("ground_z", "in [-100, -0.1]", self.ground_z);
        }
        if !(self.tree_spacing >= 3.0 && self.tree_spacing <= 1000.0) {
            return bad("tree_spacing", "in [3, 1000]", self.tree_spacing);
        }
        if !(0.0..=1.0).contains(&self.tree_probability) {
            return bad("tree_probability", "in [0, 1]", self.tree_probability);
        }
        if !(0.0..=10.0).contains(&self.undergrowth_per_cell) {
            return bad(
                "undergrowth_per_cell",
                "in [0, 10]",
                self.undergrowth_per_cell,
            );
        }
        for (field, v) in [
            ("worker_clearing", self.worker_clearing),
            ("start_clearing", self.start_clearing),
            ("margin_behind", self.margin_behind),
            ("margin_ahead", self.margin_ahead),
            ("half_width", self.half_width),
        ] {
            if !(0.0..=10_000.0).contains(&v) {
                return bad(field, "in [0, 10000]", v);
            }
        }
        if !(self.grid_cell >= 1.0 && self.grid_cell <= 100.0) {
            return bad("grid_cell", "in [1, 100]", self.grid_cell);
        }
        // Inside the trees' clearing, so no trunk stands on it.
        let panel_max = 2.0 * self.worker_clearing / std::f32::consts::SQRT_2;
        if !(0.0..=panel_max).contains(&self.signal_panel) {
            return bad(
                "signal_panel",
                &format!("in [0, {panel_max:.2}] (its corners inside worker_clearing)"),
                self.signal_panel,
            );
        }
        Ok(())
    }
}

/// The worker's vest colour (pure, saturated red: nothing else in the scene is red).
pub const VEST_RED: [f32; 3] = [0.86, 0.06, 0.06];
/// The emblem patch on the vest's front and back.
pub const VEST_WHITE: [f32; 3] = [0.96, 0.96, 0.96];
/// Height of the worker, m.
pub const WORKER_HEIGHT: f32 = 1.8;

/// SplitMix64: tiny, fast, platform-independent.
struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / 16_777_216.0)
    }

    /// Uniform in [lo, hi).
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }
}

fn jitter(rng: &mut SplitMix, c: [f32; 3], amount: f32) -> [f32; 3] {
    let k = 1.0 + rng.range(-amount, amount);
    [
        (c[0] * k).min(1.0),
        (c[1] * k).min(1.0),
        (c[2] * k).min(1.0),
    ]
}

/// Whether the scene holds the worker. [`Worker::Removed`] is the held-out evaluation's third
/// condition: the same forest with nothing to find, so no frame can show a vest pixel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Worker {
    /// The worker stands at the goal (the scenario).
    #[default]
    Drawn,
    /// The vest (and the rest of the worker) is never drawn; the forest is unchanged.
    Removed,
}

/// Fills `scene` (cleared first, buffers kept) with the forest of `seed` and the worker at
/// `goal`, then builds its grid.
pub fn build_forest(scene: &mut Scene, config: &ForestConfig, seed: u64, goal: [f32; 3]) {
    build_forest_with(scene, config, seed, goal, Worker::Drawn)
}

/// [`build_forest`], with or without the worker. The worker draws nothing from the layout's
/// random stream, so the forest of a seed is the same either way.
pub fn build_forest_with(
    scene: &mut Scene,
    config: &ForestConfig,
    seed: u64,
    goal: [f32; 3],
    worker: Worker,
) {
    let g = config.ground_z;
    let mut rng = SplitMix(seed ^ 0x5eed_f0e5_7000_0001);
    scene.clear();
    scene.set_cell_size(config.grid_cell);
    scene.environment = Environment {
        ground_z: g,
        texture_seed: rng.next_u64() as u32,
        ..Environment::default()
    };
    let (gx, gy) = (
        if goal[0].is_finite() { goal[0] } else { 0.0 },
        if goal[1].is_finite() { goal[1] } else { 0.0 },
    );
    if worker == Worker::Drawn {
        push_worker(scene, gx, gy, g);
        push_signal_panel(scene, gx, gy, g, config.signal_panel);
    }

    let s = config.tree_spacing;
    let x0 = -config.margin_behind;
    let x1 = gx.max(0.0) + config.margin_ahead;
    let (y0, y1) = (gy - config.half_width, gy + config.half_width);
    let nx = ((x1 - x0) / s).ceil().max(0.0) as usize;
    let ny = ((y1 - y0) / s).ceil().max(0.0) as usize;
    let far =
        |x: f32, y: f32, cx: f32, cy: f32, r: f32| (x - cx).powi(2) + (y - cy).powi(2) >= r * r;
    for iy in 0..ny {
        for ix in 0..nx {
            let cx = x0 + ix as f32 * s;
            let cy = y0 + iy as f32 * s;
            // A fixed number of draws per cell keeps the layout of one cell independent of
            // whether its neighbours hold trees.
            let mut cell = SplitMix(rng.next_u64());
            let present = cell.unit() < config.tree_probability;
            let x = cx + cell.range(0.1, 0.9) * s;
            let y = cy + cell.range(0.1, 0.9) * s;
            let clear = far(x, y, gx, gy, config.worker_clearing)
                && far(x, y, 0.0, 0.0, config.start_clearing);
            if present && clear {
                push_tree(scene, &mut cell, x, y, g);
            }
            // Undergrowth: bushes and rocks (detail ≥ 1) and saplings (detail 2).
            let mut n = config.undergrowth_per_cell;
            while n > 0.0 {
                let p = n.min(1.0);
                n -= 1.0;
                if cell.unit() >= p {
                    continue;
                }
                let ux = cx + cell.unit() * s;
                let uy = cy + cell.unit() * s;
                let kind = cell.unit();
                // Bushes and rocks stay off the signal panel.
                let near_worker = !far(ux, uy, gx, gy, (config.signal_panel * 0.75).max(2.5));
                let near_start = !far(ux, uy, 0.0, 0.0, 2.0);
                if near_worker || near_start {
                    continue;
                }
                push_undergrowth(scene, &mut cell, kind, ux, uy, g);
            }
        }
    }
    scene.build();
}

/// The worker: trousers, a red vest with a white patch carrying a red cross on front and back,
/// sleeves, a head; 1.8 m tall, facing −x (towards the start).
fn push_worker(scene: &mut Scene, x: f32, y: f32, g: f32) {
    let all = |shape, material| Primitive::always(shape, material).labelled(class::WORKER);
    let trousers = Material::plain([0.16, 0.18, 0.30]);
    scene.push(all(
        Shape::Box {
            min: [x - 0.13, y - 0.2, g],
            max: [x + 0.13, y + 0.2, g + 0.86],
        },
        trousers,
    ));
    // A high-visibility vest: as bright in the shade as in the sun, at every fidelity.
    let vest = Material {
        color: VEST_RED,
        pattern: Pattern::CrossPatch {
            patch: VEST_WHITE,
            cross: VEST_RED,
        },
        glow: 1.0,
    };
    scene.push(all(
        Shape::Box {
            min: [x - 0.16, y - 0.27, g + 0.86],
            max: [x + 0.16, y + 0.27, g + 1.52],
        },
        vest,
    ));
    let sleeves = Material::plain([0.20, 0.24, 0.36]);
    for side in [-1.0f32, 1.0] {
        let (a, b) = (y + side * 0.27, y + side * 0.37);
        scene.push(all(
            Shape::Box {
                min: [x - 0.08, a.min(b), g + 0.80],
                max: [x + 0.08, a.max(b), g + 1.48],
            },
            sleeves,
        ));
    }
    scene.push(all(
        Shape::Sphere {
            center: [x, y, g + WORKER_HEIGHT - 0.14],
            radius: 0.14,
        },
        Material::plain([0.80, 0.62, 0.48]),
    ));
}

/// The worker's signal panel: a square of side `side` m in the vest's red, 2 cm thick, on the
/// ground centred under the worker (nothing when `side` is 0).
fn push_signal_panel(scene: &mut Scene, x: f32, y: f32, g: f32, side: f32) {
    if side <= 0.0 {
        return;
    }
    let h = side / 2.0;
    scene.push(
        Primitive::always(
            Shape::Box {
                min: [x - h, y - h, g],
                max: [x + h, y + h, g + 0.02],
            },
            Material {
                color: VEST_RED,
                pattern: Pattern::Plain,
                glow: 1.0,
            },
        )
        .labelled(class::SIGNAL_PANEL),
    );
}

/// A conifer (trunk + cone; two tiers at detail 2) or a broadleaf tree (trunk + sphere crown; a
/// second lobe at detail 2).
fn push_tree(scene: &mut Scene, rng: &mut SplitMix, x: f32, y: f32, g: f32) {
    let bark = Material::plain(jitter(rng, [0.36, 0.25, 0.15], 0.15));
    let conifer = rng.unit() < 0.6;
    let foliage_base = if conifer {
        [0.12, 0.32, 0.14]
    } else {
        [0.22, 0.42, 0.14]
    };
    let foliage = Material::plain(jitter(rng, foliage_base, 0.2));
    let low = (0u8, 1u8);
    let high = (2u8, u8::MAX);
    if conifer {
        let height = rng.range(8.0, 13.0);
        let radius = rng.range(1.8, 2.8);
        let crown_base = g + rng.range(2.2, 3.2);
        let trunk_r = rng.range(0.22, 0.34);
        scene.push(
            Primitive::always(
                Shape::Cylinder {
                    base: [x, y, g],
                    radius: trunk_r,
                    height: crown_base - g + 0.5,
                },
                bark,
            )
            .labelled(class::TRUNK),
        );
        let crown_h = g + height - crown_base;
        scene.push(Primitive {
            shape: Shape::Cone {
                base: [x, y, crown_base],
                radius,
                height: crown_h,
            },
            material: foliage,
            detail: low,
            label: class::CANOPY,
        });
        // Two overlapping tiers: a wide lower one and a narrower upper one.
        scene.push(Primitive {
            shape: Shape::Cone {
                base: [x, y, crown_base],
                radius,
                height: crown_h * 0.62,
            },
            material: foliage,
            detail: high,
            label: class::CANOPY,
        });
        let upper = Material::plain(jitter(rng, foliage.color, 0.1));
        scene.push(Primitive {
            shape: Shape::Cone {
                base: [x, y, crown_base + crown_h * 0.38],
                radius: radius * 0.72,
                height: crown_h * 0.62,
            },
            material: upper,
            detail: high,
            label: class::CANOPY,
        });
    } else {
        let radius = rng.range(2.0, 3.0);
        let centre = g + rng.range(4.5, 6.5);
        let trunk_r = rng.range(0.2, 0.3);
        scene.push(
            Primitive::always(
                Shape::Cylinder {
                    base: [x, y, g],
                    radius: trunk_r,
                    height: centre - g,
                },
                bark,
            )
            .labelled(class::TRUNK),
        );
        scene.push(
            Primitive::always(
                Shape::Sphere {
                    center: [x, y, centre],
                    radius,
                },
                foliage,
            )
            .labelled(class::CANOPY),
        );
        let (dx, dy) = (rng.range(-0.8, 0.8), rng.range(-0.8, 0.8));
        scene.push(Primitive {
            shape: Shape::Sphere {
                center: [x + dx, y + dy, centre + radius * 0.6],
                radius: radius * 0.65,
            },
            material: Material::plain(jitter(rng, foliage.color, 0.12)),
            detail: high,
            label: class::CANOPY,
        });
    }
}

/// A bush (half-buried sphere) or rock (low box) at detail ≥ 1, or a sapling at detail 2.
fn push_undergrowth(scene: &mut Scene, rng: &mut SplitMix, kind: f32, x: f32, y: f32, g: f32) {
    if kind < 0.55 {
        let r = rng.range(0.5, 1.0);
        scene.push(Primitive {
            shape: Shape::Sphere {
                center: [x, y, g + r * 0.2],
                radius: r,
            },
            material: Material::plain(jitter(rng, [0.20, 0.38, 0.13], 0.2)),
            detail: (1, u8::MAX),
            label: class::UNDERGROWTH,
        });
    } else if kind < 0.8 {
        let (hx, hy, hz) = (
            rng.range(0.3, 0.8),
            rng.range(0.3, 0.8),
            rng.range(0.2, 0.5),
        );
        scene.push(Primitive {
            shape: Shape::Box {
                min: [x - hx, y - hy, g - 0.1],
                max: [x + hx, y + hy, g + hz],
            },
            material: Material::plain(jitter(rng, [0.50, 0.49, 0.46], 0.15)),
            detail: (1, u8::MAX),
            label: class::UNDERGROWTH,
        });
    } else {
        let h = rng.range(2.0, 3.5);
        scene.push(Primitive {
            shape: Shape::Cylinder {
                base: [x, y, g],
                radius: 0.08,
                height: h * 0.4,
            },
            material: Material::plain([0.36, 0.25, 0.15]),
            detail: (2, u8::MAX),
            label: class::UNDERGROWTH,
        });
        scene.push(Primitive {
            shape: Shape::Cone {
                base: [x, y, g + h * 0.3],
                radius: h * 0.28,
                height: h * 0.7,
            },
            material: Material::plain(jitter(rng, [0.14, 0.36, 0.15], 0.2)),
            detail: (2, u8::MAX),
            label: class::UNDERGROWTH,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn forest(seed: u64, goal: [f32; 3]) -> Scene {
        let mut s = Scene::default();
        build_forest(&mut s, &ForestConfig::default(), seed, goal);
        s
    }

    #[test]
    fn no_tree_stands_on_the_worker_or_the_start() {
        let cfg = ForestConfig::default();
        for seed in 0..20 {
            let goal = [45.0 + seed as f32 * 0.3, -12.0 + seed as f32, 0.0];
            let s = forest(seed, goal);
            for p in s.primitives() {
                if let Shape::Cylinder { base, radius, .. } = p.shape {
                    if radius > 0.15 {
                        let dw = ((base[0] - goal[0]).powi(2) + (base[1] - goal[1]).powi(2)).sqrt();
                        let ds = (base[0].powi(2) + base[1].powi(2)).sqrt();
                        assert!(dw >= cfg.worker_clearing && ds >= cfg.start_clearing);
                    }
                }
            }
        }
    }

    #[test]
    fn the_worker_stands_on_the_ground_with_the_goal_in_the_vest() {
        let s = forest(1, [45.0, 3.0, 0.0]);
        let vest = s
            .primitives()
            .iter()
            .find(|p| p.material.color == VEST_RED)
            .expect("a vest");
        let (lo, hi) = vest.bounds();
        assert!(
            lo.z < 0.0 && hi.z > 0.0,
            "goal height z = 0 is inside the vest"
        );
        assert!(lo.x < 45.0 && hi.x > 45.0 && lo.y < 3.0 && hi.y > 3.0);
        let top = s.primitives()[..5]
            .iter()
            .map(|p| p.bounds().1.z)
            .fold(f32::MIN, f32::max);
        assert!(
            (top - (-1.5 + WORKER_HEIGHT)).abs() < 1e-5,
            "1.8 m tall on the ground"
        );
        assert_eq!(s.environment.ground_z, -1.5);
    }

    #[test]
    fn every_primitive_carries_a_class_of_the_table_and_the_worker_class_goes_with_the_worker() {
        let ids: Vec<u8> = SEGMENTATION_CLASSES.iter().map(|&(id, _)| id).collect();
        assert_eq!(ids, (0..7).collect::<Vec<u8>>());
        let config = ForestConfig {
            signal_panel: 5.0,
            ..ForestConfig::default()
        };
        let mut s = Scene::default();
        build_forest(&mut s, &config, 4, [45.0, 0.0, 0.0]);
        let count = |c: u8| s.primitives().iter().filter(|p| p.label == c).count();
        assert!(s.primitives().iter().all(|p| ids.contains(&p.label)));
        for c in [
            class::TRUNK,
            class::CANOPY,
            class::WORKER,
            class::SIGNAL_PANEL,
            class::UNDERGROWTH,
        ] {
            assert!(count(c) > 0, "class {c}");
        }
        // The vest's red is the worker's or the panel's.
        for p in s
            .primitives()
            .iter()
            .filter(|p| p.material.color == VEST_RED)
        {
            assert!(p.label == class::WORKER || p.label == class::SIGNAL_PANEL);
        }
        let mut removed = Scene::default();
        build_forest_with(&mut removed, &config, 4, [45.0, 0.0, 0.0], Worker::Removed);
        assert!(removed
            .primitives()
            .iter()
            .all(|p| p.label != class::WORKER && p.label != class::SIGNAL_PANEL));
    }

    #[test]
    fn same_seed_same_forest_and_different_seed_different_forest() {
        let a = forest(3, [45.0, 0.0, 0.0]);
        let b = forest(3, [45.0, 0.0, 0.0]);
        let c = forest(4, [45.0, 0.0, 0.0]);
        assert_eq!(a.primitives(), b.primitives());
        assert_ne!(a.primitives(), c.primitives());
        // A few hundred trees over the near-goal forest (245 × 320 m at 12 m spacing ≈ 540 cells).
        let trunks = a
            .primitives()
            .iter()
            .filter(|p| matches!(p.shape, Shape::Cylinder { radius, .. } if radius > 0.15))
            .count();
        assert!((300..600).contains(&trunks), "{trunks} trees");
    }

    #[test]
    fn rebuilding_reuses_the_scene() {
        let mut s = forest(1, [235.0, 40.0, 0.0]);
        let far_count = s.primitives().len();
        build_forest(&mut s, &ForestConfig::default(), 1, [45.0, 0.0, 0.0]);
        assert!(
            s.primitives().len() < far_count,
            "the near forest is smaller"
        );
        assert_eq!(s.primitives(), forest(1, [45.0, 0.0, 0.0]).primitives());
    }

    /// The signal panel: a vest-red square on the ground under the worker, gone with the worker,
    /// and at side 0 (the default) the scene is the thesis task's, primitive for primitive.
    #[test]
    fn the_signal_panel_lies_under_the_worker_and_goes_with_it() {
        let goal = [60.0, -8.0, 0.0];
        let panel = ForestConfig {
            signal_panel: 5.0,
            ..ForestConfig::default()
        };
        // [min x, min y, min z, max x, max y, max z] of every vest-red primitive.
        let reds = |s: &Scene| -> Vec<[f32; 6]> {
            s.primitives()
                .iter()
                .filter(|p| p.material.color == VEST_RED)
                .map(|p| {
                    let (lo, hi) = p.bounds();
                    [lo.x, lo.y, lo.z, hi.x, hi.y, hi.z]
                })
                .collect()
        };
        let mut s = Scene::default();
        build_forest(&mut s, &panel, 2, goal);
        let with_panel = reds(&s);
        let without = reds(&forest(2, goal));
        assert_eq!(
            with_panel.len(),
            without.len() + 1,
            "one panel beside the vest"
        );
        let b = *with_panel
            .iter()
            .find(|b| b[3] - b[0] > 4.0)
            .expect("a panel 5 m wide");
        let g = panel.ground_z;
        assert!((b[0] - 57.5).abs() < 1e-4 && (b[3] - 62.5).abs() < 1e-4);
        assert!((b[1] + 10.5).abs() < 1e-4 && (b[4] + 5.5).abs() < 1e-4);
        assert!(
            (b[2] - g).abs() < 1e-4 && b[5] - g < 0.05,
            "flat on the ground"
        );
        build_forest_with(&mut s, &panel, 2, goal, Worker::Removed);
        assert!(
            reds(&s).is_empty(),
            "the worker-removed condition removes the panel"
        );
        // No bush or rock on the panel: nothing but the worker and the panel near it, low down.
        build_forest(&mut s, &panel, 2, goal);
        let others_on_panel = s
            .primitives()
            .iter()
            .filter(|p| p.material.color != VEST_RED)
            .filter(|p| {
                let (lo, hi) = p.bounds();
                lo.x < 62.5 && hi.x > 57.5 && lo.y < -5.5 && hi.y > -10.5 && lo.z < g + 0.5
            })
            .count();
        assert!(
            others_on_panel <= 5,
            "{others_on_panel} primitives cover the panel"
        );
        let default = ForestConfig {
            signal_panel: 0.0,
            ..ForestConfig::default()
        };
        build_forest(&mut s, &default, 2, goal);
        assert_eq!(s.primitives(), forest(2, goal).primitives());
    }

    #[test]
    fn validation_names_the_field() {
        let c = ForestConfig {
            tree_probability: 1.5,
            ..ForestConfig::default()
        };
        assert_eq!(
            c.validate("render.forest").unwrap_err().to_string(),
            "config field render.forest.tree_probability must be in [0, 1] (got 1.5)"
        );
        let c = ForestConfig {
            ground_z: 0.5,
            ..ForestConfig::default()
        };
        assert!(c
            .validate("render.forest")
            .unwrap_err()
            .to_string()
            .contains("ground_z"));
        ForestConfig::default().validate("render.forest").unwrap();
        let c = ForestConfig {
            signal_panel: 9.0,
            ..ForestConfig::default()
        };
        assert_eq!(
            c.validate("render.forest").unwrap_err().to_string(),
            "config field render.forest.signal_panel must be in [0, 8.49] (its corners inside worker_clearing) (got 9)"
        );
    }
}
