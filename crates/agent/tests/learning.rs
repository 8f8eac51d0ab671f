//! Learning tests: PPO must solve two tiny continuous-control tasks within a bounded budget.
//!
//! - `point_mass_reaches_goal`: vector observation only (position and goal).
//! - `image_only_blob_steering`: the goal's position is only in a 16×16 egocentric image (the
//!   vector observation is empty), so success shows that gradients flow through the encoder.
//!
//! The toy environments live here: ficl-agent must not depend on the drone. Each test compares
//! the trained deterministic policy against a threshold far from what the untrained policy
//! scores (both printed). Budgets are sized to run in well under 60 s in release mode.

use ficl_agent::{Agent, NetworkConfig, ObsSpec, PpoConfig, Rollout, Transition};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A 2-D point mass: `p += 0.2·a`; reward `−|p − g|` after the move; terminated within 0.1 of the
/// goal; truncated after `horizon` steps.
struct PointMass {
    p: [f32; 2],
    g: [f32; 2],
    t: usize,
    horizon: usize,
    /// Draw an egocentric image instead of exposing the goal in the vector.
    image: bool,
}

const IMG: usize = 16;

impl PointMass {
    fn spec(image: bool) -> ObsSpec {
        if image {
            ObsSpec {
                vector_len: 0,
                image: Some((IMG, IMG)),
                planes: Default::default(),
            }
        } else {
            ObsSpec {
                vector_len: 4,
                image: None,
                planes: Default::default(),
            }
        }
    }

    fn reset(&mut self, rng: &mut impl Rng) {
        self.p = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        self.g = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        self.t = 0;
    }

    fn dist(&self) -> f32 {
        ((self.p[0] - self.g[0]).powi(2) + (self.p[1] - self.g[1]).powi(2)).sqrt()
    }

    fn observe(&self, v: &mut Vec<f32>, img: &mut Vec<u8>) {
        if !self.image {
            v.extend_from_slice(&[self.p[0], self.p[1], self.g[0], self.g[1]]);
            return;
        }
        // Egocentric: the goal is drawn 4 px per unit away from the centre, as a 3×3 orange blob
        // on a dark grey background, clamped to the frame.
        let base = img.len();
        img.resize(base + IMG * IMG * 3, 30);
        let c = |d: f32| ((IMG as f32 / 2.0 + 4.0 * d).round() as i32).clamp(1, IMG as i32 - 2);
        let (cx, cy) = (c(self.g[0] - self.p[0]), c(self.g[1] - self.p[1]));
        for y in cy - 1..=cy + 1 {
            for x in cx - 1..=cx + 1 {
                let o = base + (y as usize * IMG + x as usize) * 3;
                img[o..o + 3].copy_from_slice(&[255, 140, 0]);
            }
        }
    }

    fn step(&mut self, a: &[f32]) -> (f32, bool, bool) {
        for (p, a) in self.p.iter_mut().zip(a) {
            *p = (*p + 0.2 * a.clamp(-1.0, 1.0)).clamp(-1.5, 1.5);
        }
        self.t += 1;
        let d = self.dist();
        let terminated = d < 0.1;
        (-d, terminated, !terminated && self.t >= self.horizon)
    }
}

/// Mean undiscounted return of the deterministic policy over `episodes` fixed-seed episodes.
fn evaluate(agent: &mut Agent, image: bool, horizon: usize, episodes: usize) -> f32 {
    let mut rng = ChaCha8Rng::seed_from_u64(12345);
    let mut total = 0.0;
    for _ in 0..episodes {
        let mut env = PointMass {
            p: [0.0; 2],
            g: [0.0; 2],
            t: 0,
            horizon,
            image,
        };
        env.reset(&mut rng);
        loop {
            let (mut v, mut img) = (Vec::new(), Vec::new());
            env.observe(&mut v, &mut img);
            let out = agent.act(&v, &img, 1, true).unwrap();
            let (r, term, trunc) = env.step(&out.actions);
            total += r;
            if term || trunc {
                break;
            }
        }
    }
    total / episodes as f32
}

/// PPO on `num_envs` point masses, `steps` steps each per iteration, cut at iteration ends.
fn train(
    agent: &mut Agent,
    image: bool,
    horizon: usize,
    num_envs: usize,
    steps: usize,
    iterations: usize,
) {
    let spec = PointMass::spec(image);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut envs: Vec<PointMass> = (0..num_envs)
        .map(|_| {
            let mut e = PointMass {
                p: [0.0; 2],
                g: [0.0; 2],
                t: 0,
                horizon,
                image,
            };
            e.reset(&mut rng);
            e
        })
        .collect();
    let (vl, il) = (spec.vector_len, spec.image_len());
    let mut rollout = Rollout::new(spec, 2);
    for it in 0..iterations {
        rollout.clear();
        for _ in 0..steps {
            let (mut v, mut img) = (Vec::new(), Vec::new());
            envs.iter().for_each(|e| e.observe(&mut v, &mut img));
            let out = agent.act(&v, &img, num_envs, false).unwrap();
            for (i, env) in envs.iter_mut().enumerate() {
                let (r, terminated, truncated) = env.step(&out.actions[i * 2..i * 2 + 2]);
                let (mut fv, mut fi) = (Vec::new(), Vec::new());
                if truncated {
                    env.observe(&mut fv, &mut fi);
                }
                rollout
                    .push(
                        i,
                        &Transition {
                            vector: &v[i * vl..(i + 1) * vl],
                            image: &img[i * il..(i + 1) * il],
                            sample: &out.samples[i * 2..i * 2 + 2],
                            log_prob: out.log_probs[i],
                            value: out.values[i],
                            reward: r,
                            terminated,
                            truncated,
                            final_vector: &fv,
                            final_image: &fi,
                        },
                    )
                    .unwrap();
                if terminated || truncated {
                    env.reset(&mut rng);
                }
            }
        }
        for (i, env) in envs.iter().enumerate() {
            let (mut v, mut img) = (Vec::new(), Vec::new());
            env.observe(&mut v, &mut img);
            rollout.cut(i, &v, &img).unwrap();
        }
        let m = agent
            .update(&rollout, it as f64 / iterations as f64)
            .unwrap();
        assert!(m.policy_loss.is_finite() && m.value_loss.is_finite());
    }
}

#[test]
fn point_mass_reaches_goal() {
    let net = NetworkConfig {
        trunk: vec![64, 64],
        ..Default::default()
    };
    let ppo = PpoConfig {
        learning_rate: 1e-3,
        update_epochs: 4,
        ..Default::default()
    };
    let mut agent = Agent::new(&net, &ppo, PointMass::spec(false), 2, 1).unwrap();
    let horizon = 30;
    let before = evaluate(&mut agent, false, horizon, 50);
    let t = std::time::Instant::now();
    train(&mut agent, false, horizon, 8, 64, 60);
    let after = evaluate(&mut agent, false, horizon, 50);
    println!(
        "point mass: return {before:.2} → {after:.2} in {:.1} s",
        t.elapsed().as_secs_f64()
    );
    // The untrained policy barely moves (measured ≈ −34); heading straight for the goal ≈ −3.
    assert!(
        after > -6.0,
        "point mass: mean return {after:.2} (untrained {before:.2})"
    );
}

#[test]
fn image_only_blob_steering() {
    let net = NetworkConfig {
        trunk: vec![64],
        ..Default::default()
    };
    let ppo = PpoConfig {
        learning_rate: 1e-3,
        update_epochs: 4,
        ..Default::default()
    };
    let mut agent = Agent::new(&net, &ppo, PointMass::spec(true), 2, 2).unwrap();
    let horizon = 20;
    let before = evaluate(&mut agent, true, horizon, 50);
    let t = std::time::Instant::now();
    train(&mut agent, true, horizon, 8, 64, 60);
    let after = evaluate(&mut agent, true, horizon, 50);
    println!(
        "image blob: return {before:.2} → {after:.2} in {:.1} s",
        t.elapsed().as_secs_f64()
    );
    // Untrained ≈ −23 (measured): without reading the image no policy does much better.
    assert!(
        after > -6.0,
        "image blob: mean return {after:.2} (untrained {before:.2})"
    );
}
