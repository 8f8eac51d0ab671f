//! Episode parameters: how a task (difficulty, fidelity) and an RNG become one episode's goal,
//! observation offsets, time limit and scene seed (thesis eq. 4.1, 4.14, tables 4.2–4.4).
//!
//! Sampling is a separate function from using the parameters, so a caller (the `ficl trace`
//! command, tests) can override the goal or offsets. The RNG draws are always the same seven, in
//! the same order (goal x, y, z; offset x, y, z; scene seed), whatever the config, so a given seed
//! gives the same episode with or without a camera.

use rand::{Rng, RngCore};

use crate::config::{DifficultyLevel, DroneConfig};

/// Everything random about one episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeParams {
    /// Index into `DroneConfig::difficulties`.
    pub difficulty: usize,
    /// Fidelity index, passed on to the camera.
    pub fidelity: usize,
    /// True goal position (x_g, y_g, z_g), m. Never observed.
    pub goal: [f64; 3],
    /// Observation offsets (s_x, s_y, s_z), m: the agent sees the drone relative to goal + offset.
    pub offset: [f64; 3],
    /// Seed for the episode's scene (camera world), drawn from the same RNG.
    pub scene_seed: u64,
}

impl EpisodeParams {
    /// Draw goal = mean + U[−spread, spread) and offsets ~ U[−range, range) per axis.
    pub fn sample(
        config: &DroneConfig,
        difficulty: usize,
        fidelity: usize,
        rng: &mut dyn RngCore,
    ) -> Self {
        let level: &DifficultyLevel = &config.difficulties[difficulty];
        let mut symmetric = |half: f64| half * (2.0 * rng.random::<f64>() - 1.0);
        let goal = std::array::from_fn(|i| level.goal_mean[i] + symmetric(level.goal_spread[i]));
        let range = config.episode.offset_range;
        let offset = std::array::from_fn(|_| symmetric(range));
        let scene_seed = rng.next_u64();
        Self {
            difficulty,
            fidelity,
            goal,
            offset,
            scene_seed,
        }
    }

    /// Start distance d0 from the origin (where every episode starts) to the goal, m.
    pub fn start_distance(&self) -> f64 {
        norm(self.goal)
    }
}

/// `Tmax = ceil(factor · d0)` steps, at least 1. The product is first snapped to the nearest
/// integer when within 1e-9 of it, so that exact products such as 6.4·45 = 288 are not bumped to
/// 289 by binary rounding (6.4 is not representable).
pub fn time_limit(factor: f64, start_distance: f64) -> u32 {
    let x = factor * start_distance;
    let nearest = x.round();
    let t = if (x - nearest).abs() <= 1e-9 * x.abs().max(1.0) {
        nearest
    } else {
        x.ceil()
    };
    t.clamp(1.0, u32::MAX as f64) as u32
}

/// Euclidean norm of a 3-vector.
#[inline]
pub fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn time_limit_is_ceil_of_6_4_d0() {
        // Exact products stay exact despite 6.4 not being representable: 6.4·45 = 288.
        assert_eq!(time_limit(6.4, 45.0), 288);
        assert_eq!(time_limit(6.4, 105.0), 672);
        assert_eq!(time_limit(6.4, 235.0), 1504);
        // Otherwise rounded up: 6.4·45.1 = 288.64 → 289; 6.4·10.01 = 64.064 → 65.
        assert_eq!(time_limit(6.4, 45.1), 289);
        assert_eq!(time_limit(6.4, 10.01), 65);
        assert_eq!(time_limit(6.4, 0.0), 1);
    }

    #[test]
    fn goals_and_offsets_stay_in_their_ranges() {
        let config = DroneConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for difficulty in 0..3 {
            let level = &config.difficulties[difficulty];
            for _ in 0..2000 {
                let p = EpisodeParams::sample(&config, difficulty, 1, &mut rng);
                assert_eq!((p.difficulty, p.fidelity), (difficulty, 1));
                for i in 0..3 {
                    assert!((p.goal[i] - level.goal_mean[i]).abs() <= level.goal_spread[i]);
                    assert!(p.offset[i].abs() <= 30.0);
                }
                assert_eq!(p.goal[2], 0.0);
            }
        }
        // The offsets use the whole range (not stuck near 0).
        let max = (0..2000)
            .map(|_| EpisodeParams::sample(&config, 0, 0, &mut rng).offset[1].abs())
            .fold(0.0, f64::max);
        assert!(max > 29.0, "{max}");
    }

    #[test]
    fn same_seed_same_episode() {
        let config = DroneConfig::default();
        let a = EpisodeParams::sample(&config, 2, 0, &mut ChaCha8Rng::seed_from_u64(9));
        let b = EpisodeParams::sample(&config, 2, 0, &mut ChaCha8Rng::seed_from_u64(9));
        assert_eq!(a, b);
        assert!((a.start_distance() - norm(a.goal)).abs() == 0.0);
    }
}
