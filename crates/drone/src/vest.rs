//! Which pixels of a camera frame show the worker's vest: the colour test the oracle detector
//! of [`reference`](crate::reference) turns on, and the held-out evaluation's tests use to check
//! that a blanked or worker-less frame shows nothing to find.
//!
//! The vest is drawn in [`VEST_RED`](crate::scene::VEST_RED) with full glow (`scene.rs`: as bright in the shade as in
//! the sun), and nothing else in the scene is red: bark, skin, rocks and soil all have a green
//! channel above 2/5 of their red one. So a pixel is vest-coloured when it is bright red and
//! clearly redder than green and blue. Fog blends the vest towards the sky colour, and beyond a
//! profile's draw distance it is not drawn at all: this test counts the pixels the agent is
//! actually shown at that fidelity, not where the worker is. It reads pixels only; it knows no
//! camera geometry.

/// Smallest red channel of a vest pixel (of 255): a fogged or dark remnant is not counted.
pub const VEST_MIN_RED: u8 = 80;

/// Whether one RGB pixel is vest-coloured: red ≥ [`VEST_MIN_RED`] and red > 2.5 × green and
/// > 2.5 × blue ([`VEST_RED`](crate::scene::VEST_RED) is 0.86 / 0.06 / 0.06, a ratio of 14).
#[inline]
pub fn is_vest_pixel(p: &[u8]) -> bool {
    let (r, g, b) = (p[0] as u32, p[1] as u32, p[2] as u32);
    r >= VEST_MIN_RED as u32 && 2 * r > 5 * g && 2 * r > 5 * b
}

/// Number of vest-coloured pixels in an RGB image (`h · w · 3` bytes, row-major).
pub fn vest_pixels(image: &[u8]) -> usize {
    image.chunks_exact(3).filter(|p| is_vest_pixel(p)).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use crate::forest_camera::{blank_sky_rgb, ForestCamera, RenderConfig};
    use crate::scene::{Worker, VEST_RED};

    #[test]
    fn the_vest_colour_passes_and_the_rest_of_the_scene_does_not() {
        let q = |c: [f32; 3]| c.map(|v| (v * 255.0 + 0.5) as u8);
        assert!(is_vest_pixel(&q(VEST_RED)));
        // Bark, skin, rock, foliage, trousers, the sky: the scene's other materials.
        for c in [
            [0.36, 0.25, 0.15],
            [0.80, 0.62, 0.48],
            [0.50, 0.49, 0.46],
            [0.22, 0.42, 0.14],
            [0.16, 0.18, 0.30],
        ] {
            assert!(!is_vest_pixel(&q(c)), "{c:?}");
        }
        assert!(!is_vest_pixel(&blank_sky_rgb()));
        // A dark red (a vest deep in fog or shadow) is not counted.
        assert!(!is_vest_pixel(&[79, 0, 0]));
        assert!(is_vest_pixel(&[80, 31, 31]));
        assert!(!is_vest_pixel(&[80, 32, 31]));
        assert_eq!(vest_pixels(&[200, 10, 10, 0, 0, 0, 90, 5, 5]), 2);
    }

    /// The held-out conditions' premise: in front of the worker a frame shows vest pixels; the
    /// same view with the worker removed, or blanked, shows none — at every fidelity, for many
    /// forests and poses.
    #[test]
    fn a_worker_less_or_blank_frame_has_no_vest_pixels_and_a_frame_facing_the_worker_has_some() {
        let config = RenderConfig::default();
        let names = config.level_names();
        let n = 64;
        let mut seen = ForestCamera::new(&config, n, n, &names).unwrap();
        let mut empty = seen.clone().with_worker(Worker::Removed);
        let mut image = vec![0u8; n * n * 3];
        for seed in 0..6u64 {
            let goal = [40.0 + seed as f32 * 7.0, -10.0 + 4.0 * seed as f32, 0.0];
            for fidelity in 0..names.len() {
                seen.reset(seed, goal, fidelity).unwrap();
                empty.reset(seed, goal, fidelity).unwrap();
                // 12 m in front of the worker, looking at it.
                seen.render([goal[0] - 12.0, goal[1], 0.0], 0.0, 0.0, &mut image);
                assert!(
                    vest_pixels(&image) >= 2,
                    "seed {seed} fidelity {fidelity}: no vest pixels in front of the worker"
                );
                for k in 0..16 {
                    let a = k as f32 * std::f32::consts::TAU / 16.0;
                    let pos = [goal[0] - 15.0 * a.cos(), goal[1] - 15.0 * a.sin(), 0.0];
                    empty.render(pos, -0.1, a, &mut image);
                    assert_eq!(
                        vest_pixels(&image),
                        0,
                        "seed {seed} fidelity {fidelity} view {k}: vest pixels without a worker"
                    );
                }
            }
        }
        let blank: Vec<u8> = blank_sky_rgb().repeat(n * n);
        assert_eq!(vest_pixels(&blank), 0);
    }

    /// The signal panel (`render.forest.signal_panel`) is what a camera 40 m above the ground
    /// finds: looking down at the worker 40 m ahead (57 m away) the vest alone shows nothing and
    /// the panel several pixels at LF1 (no fog) and HF; LF2's denser fog (0.008 against HF's
    /// 0.006) blends it past the colour test. The worker-removed view shows none.
    #[test]
    fn from_above_the_signal_panel_shows_where_the_vest_alone_does_not() {
        let camera = |panel: f32, worker: Worker| {
            let mut config = RenderConfig::default();
            config.forest.ground_z = -40.0;
            config.forest.signal_panel = panel;
            let names = config.level_names();
            let c = ForestCamera::new(&config, 64, 64, &names).unwrap();
            (c.with_worker(worker), names)
        };
        let (mut bare, names) = camera(0.0, Worker::Drawn);
        let (mut marked, _) = camera(5.0, Worker::Drawn);
        let (mut empty, _) = camera(5.0, Worker::Removed);
        let mut image = vec![0u8; 64 * 64 * 3];
        let goal = [40.0, 0.0, 0.0];
        let down = -1.0f32.atan(); // 40 m down, 40 m ahead
        let mut panel_pixels = std::collections::BTreeMap::new();
        for (fidelity, name) in names.iter().enumerate() {
            let mut count = |c: &mut ForestCamera| {
                c.reset(3, goal, fidelity).unwrap();
                c.render([0.0, 0.0, 0.0], down, 0.0, &mut image);
                vest_pixels(&image)
            };
            let (b, m, e) = (count(&mut bare), count(&mut marked), count(&mut empty));
            assert!(b == 0 && e == 0, "{name}: vest alone {b}, removed {e}");
            panel_pixels.insert(name.as_str(), m);
        }
        assert!(
            panel_pixels["LF1"] >= 4 && panel_pixels["HF"] >= 4,
            "{panel_pixels:?}"
        );
        assert!(panel_pixels["LF2"] < panel_pixels["HF"], "{panel_pixels:?}");
    }

    /// The segmentation plane agrees with the oracle's colour test: every vest-coloured pixel
    /// lies in the worker or signal-panel class (at LF2, whose RGB is bilinearly resized while
    /// the classes are not, within one pixel of it), from the ground and from 40 m up; with
    /// the worker removed no pixel of either class remains, and the RGB bytes are those of a
    /// camera without planes.
    #[test]
    fn vest_pixels_lie_in_the_worker_or_panel_class_and_a_removed_worker_leaves_no_class() {
        use crate::scene::class;
        use ficl_core::env::ImagePlanes;
        let planes = ImagePlanes {
            depth: true,
            segmentation: true,
        };
        let n = 48;
        let (rgb_len, seg) = (n * n * 3, n * n * 7..n * n * 8);
        let mut checked = 0;
        for ground_z in [-1.5f32, -40.0] {
            let mut config = RenderConfig::default();
            config.forest.ground_z = ground_z;
            config.forest.signal_panel = 5.0;
            let names = config.level_names();
            let plain = ForestCamera::new(&config, n, n, &names).unwrap();
            let mut rgb_only = plain.clone();
            let mut seen = plain.clone().with_planes(planes);
            let mut empty = seen.clone().with_worker(Worker::Removed);
            let (mut a, mut b) = (vec![0u8; rgb_len], vec![0u8; n * n * 8]);
            for seed in 0..4u64 {
                let goal = [40.0 + seed as f32 * 5.0, -6.0 + 4.0 * seed as f32, 0.0];
                for (fidelity, name) in names.iter().enumerate() {
                    for c in [&mut rgb_only, &mut seen, &mut empty] {
                        c.reset(seed, goal, fidelity).unwrap();
                    }
                    let (pos, pitch) = if ground_z > -2.0 {
                        ([goal[0] - 12.0, goal[1], 0.0], 0.0)
                    } else {
                        ([0.0, 0.0, 0.0], -1.0f32.atan())
                    };
                    let yaw = goal[1].atan2(goal[0] - pos[0]);
                    rgb_only.render(pos, pitch, yaw, &mut a);
                    seen.render(pos, pitch, yaw, &mut b);
                    assert_eq!(a[..], b[..rgb_len], "seed {seed} fidelity {fidelity}");
                    let labels = &b[seg.clone()];
                    let is_target = |l: u8| l == class::WORKER || l == class::SIGNAL_PANEL;
                    let reach = if name == "LF2" { 1 } else { 0 };
                    for (k, px) in b[..rgb_len].chunks(3).enumerate() {
                        if !is_vest_pixel(px) {
                            continue;
                        }
                        let (i, j) = ((k / n) as i64, (k % n) as i64);
                        let near = (-reach..=reach)
                            .flat_map(|di| (-reach..=reach).map(move |dj| (di, dj)));
                        let inside = near
                            .filter_map(|(di, dj)| {
                                let (y, x) = (i + di, j + dj);
                                (0..n as i64).contains(&y).then_some(())?;
                                (0..n as i64).contains(&x).then_some(())?;
                                Some(labels[y as usize * n + x as usize])
                            })
                            .any(is_target);
                        assert!(
                            inside,
                            "seed {seed} fidelity {fidelity} pixel {k}: vest colour, class {}",
                            labels[k]
                        );
                        checked += 1;
                    }
                    empty.render(pos, pitch, yaw, &mut b);
                    assert!(
                        !b[seg.clone()].iter().any(|&l| is_target(l)),
                        "seed {seed} fidelity {fidelity}: a worker class without the worker"
                    );
                }
            }
        }
        assert!(checked > 50, "only {checked} vest pixels checked");
    }
}
