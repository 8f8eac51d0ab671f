//! FICL in one loop, read top to bottom: the drone environments, the PPO student, the
//! cost-aware teacher, the rollout, the update, the evaluation. `ficl train` runs the same
//! parts with logging, checkpoints, budgets and resume (`ficl_experiment::run::runner`); this is
//! what is left without them. Tiny on purpose (16×16 images, a small network, 4 environments):
//!
//!     cargo run --release -p ficl --example train_minimal -- [iterations]
//!
//! It shows the parts working together, not a student that learns the task in a few iterations.

use std::time::Instant;

use ficl_agent::{Agent, NetworkConfig, PpoConfig, Rollout, Transition};
use ficl_core::teacher::{Outcome, TeacherConfig};
use ficl_core::vec_env::VecEnv;
use ficl_core::{build_teacher, Curriculum, CurriculumConfig};
use ficl_drone::{DroneConfig, RenderConfig, Scenario};
use rand::SeedableRng;

const ENVS: usize = 4;
/// Decisions each environment takes per outer iteration.
const STEPS_PER_ENV: usize = 64;
/// Evaluate on the target task every this many iterations, with this many episodes.
const EVAL_EVERY: u64 = 2;
const EVAL_EPISODES: usize = 4;

fn main() -> anyhow::Result<()> {
    let iterations: u64 = std::env::args().nth(1).map_or(Ok(4), |s| s.parse())?;

    // 1. The curriculum: 2 difficulties × 2 fidelities = 4 tasks; the target is far/HF.
    let curriculum = Curriculum::from_config(&CurriculumConfig {
        difficulties: vec!["near".into(), "far".into()],
        fidelities: vec!["LF1".into(), "HF".into()],
        target: None,
    })?;

    // 2. The environments: the drone scenario of docs/method.md §7, one decision every 4
    //    physics steps, each task's camera rendering its fidelity; the worker 12 m (near) or
    //    28 m (far) away instead of the thesis's 45 and 235, so that episodes end within an
    //    iteration here.
    let drone: DroneConfig = toml::from_str(
        r#"
        decision_interval = 4
        image = { height = 16, width = 16 }
        [[difficulties]]
        name = "near"
        goal_mean = [12.0, 0.0, 0.0]
        goal_spread = [2.0, 4.0, 0.0]
        [[difficulties]]
        name = "far"
        goal_mean = [28.0, 0.0, 0.0]
        goal_spread = [2.0, 8.0, 0.0]
        "#,
    )?;
    let scenario = Scenario::new(&drone, &RenderConfig::default(), &curriculum)?;
    let mut envs = VecEnv::new(scenario.envs(ENVS)?, 0, 1)?;
    let spec = envs.obs_spec();

    // 3. The student: PPO with a small residual CNN on the image beside the state vector.
    let network: NetworkConfig = toml::from_str(
        "trunk = [32]\n[encoder]\nstem = { channels = 8, kernel = 4, stride = 2 }\n\
         stages = [{ channels = 8, blocks = 1, downsample = \"stride\" }]\nembed = 32",
    )?;
    let ppo: PpoConfig = toml::from_str("update_epochs = 2\nminibatch_size = 128")?;
    let mut agent = Agent::new(&network, &ppo, spec, envs.action_len(), 1)?;

    // 4. The teacher: TSCL Window with the meta-reward β·|slope| / cost (FICL, eq. 3.2), its
    //    costs the measured seconds per step of each task.
    let mut teacher = build_teacher(&TeacherConfig::default(), &curriculum)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);

    for i in 1..=iterations {
        // 5. Collect: the teacher picks a task; every environment runs it for STEPS_PER_ENV
        //    decisions (episodes restart as they end), each step stored for PPO.
        let task = teacher.sample(&mut rng);
        envs.reset_all(task)?;
        let mut rollout = Rollout::new(spec, envs.action_len());
        let t0 = Instant::now();
        for _ in 0..STEPS_PER_ENV {
            let (vectors, images) = (envs.vectors().to_vec(), envs.images().to_vec());
            let act = agent.act(&vectors, &images, ENVS, false)?;
            envs.step(&act.actions)?;
            let (vl, il, al) = (spec.vector_len, spec.image_len(), envs.action_len());
            for e in 0..ENVS {
                rollout.push(
                    e,
                    &Transition {
                        vector: &vectors[e * vl..(e + 1) * vl],
                        image: &images[e * il..(e + 1) * il],
                        sample: &act.samples[e * al..(e + 1) * al],
                        log_prob: act.log_probs[e],
                        value: act.values[e],
                        reward: envs.rewards()[e],
                        terminated: envs.terminated()[e],
                        truncated: envs.truncated()[e],
                        final_vector: envs.final_vector(e),
                        final_image: envs.final_image(e),
                    },
                )?;
            }
        }
        // Episodes still running are cut here and bootstrapped from their next observation.
        for e in 0..ENVS {
            let (vl, il) = (spec.vector_len, spec.image_len());
            rollout.cut(
                e,
                &envs.vectors()[e * vl..(e + 1) * vl],
                &envs.images()[e * il..(e + 1) * il],
            )?;
        }
        let sample_s = t0.elapsed().as_secs_f64();

        // 6. Update: PPO on the iteration's steps (progress anneals the learning rate).
        let metrics = agent.update(&rollout, i as f64 / iterations as f64)?;

        // 7. Observe: the teacher gets the task's mean return over the episodes that ended and
        //    its cost in seconds per step (no episode ended: nothing to learn from this time).
        let episodes = envs.take_episodes();
        if !episodes.is_empty() {
            let mean_return =
                episodes.iter().map(|e| e.episode_return).sum::<f64>() / episodes.len() as f64;
            teacher.observe(&Outcome {
                task,
                iteration: i,
                mean_return,
                cost: sample_s / (ENVS * STEPS_PER_ENV) as f64,
            });
        }
        println!(
            "iteration {i}: {} · {} episodes · value loss {:.4} · P(task) {:?}",
            curriculum.label(task).unwrap_or_default(),
            episodes.len(),
            metrics.value_loss,
            teacher
                .probabilities()
                .iter()
                .map(|p| (p * 100.0).round() / 100.0)
                .collect::<Vec<_>>()
        );

        // 8. Evaluate: the deterministic policy on the target task, fresh episodes.
        if i % EVAL_EVERY == 0 {
            let mut eval = VecEnv::new(scenario.envs(EVAL_EPISODES)?, 0, 1000 + i)?;
            eval.set_auto_reset(ficl_core::vec_env::AutoReset::Off);
            eval.reset_all(curriculum.target())?;
            let mut actions = vec![0.0; EVAL_EPISODES * eval.action_len()];
            eval.run_until_all_finished(10_000, &mut actions, |v, out| {
                let act = agent.act(v.vectors(), v.images(), EVAL_EPISODES, true);
                out.copy_from_slice(&act.expect("a checked batch").actions);
            })?;
            let done = eval.take_episodes();
            let reached = done.iter().filter(|e| e.goal_reached).count();
            let mean = done.iter().map(|e| e.episode_return).sum::<f64>() / done.len() as f64;
            println!("  eval on far/HF: mean return {mean:.4}, goal reached in {reached}/{EVAL_EPISODES}");
        }
    }
    Ok(())
}
