//! Test fixtures for the outer loop: a 1-D walk-to-the-goal environment and a tiny student
//! whose gain moves towards 1 at every update, so loop bookkeeping (budgets, logs,
//! checkpoints, resume, evaluation) is tested in milliseconds without a neural network.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{bail, Result};
use ficl_core::curriculum::{Curriculum, CurriculumConfig};
use ficl_core::env::{Env, EnvError, ObsSpec, Step};
use ficl_core::teacher::{build_teacher, TeacherConfig};
use ficl_core::{Task, TaskId};
use ficl_run_dir::metrics::UpdateMetrics;
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::{Budget, CostRegime, ExperimentConfig, FixedCost, RunConfig, Schedule};
use crate::run::runner::RunSetup;
use crate::run::student::{Act, StepRecord, Student};

/// A point on a line that must walk to a goal `2·(difficulty+1) + U[0,1)` away.
pub(crate) struct LineEnv {
    tasks: Vec<Task>,
    x: f32,
    goal: f32,
    t: u32,
    tmax: u32,
    reached: bool,
}

impl LineEnv {
    pub(crate) fn new(tasks: Vec<Task>) -> Self {
        LineEnv {
            tasks,
            x: 0.0,
            goal: 0.0,
            t: 0,
            tmax: 1,
            reached: false,
        }
    }
}

impl Env for LineEnv {
    fn obs_spec(&self) -> ObsSpec {
        ObsSpec {
            vector_len: 1,
            image: None,
            planes: Default::default(),
        }
    }
    fn action_len(&self) -> usize {
        1
    }
    fn reset(
        &mut self,
        task: TaskId,
        rng: &mut dyn RngCore,
        vector: &mut [f32],
        _: &mut [u8],
    ) -> Result<(), EnvError> {
        let t = self.tasks.get(task.0).ok_or(EnvError::UnknownTask(task))?;
        self.goal = 2.0 * (t.difficulty as f32 + 1.0) + rng.random::<f32>();
        self.x = 0.0;
        self.t = 0;
        self.tmax = (4.0 * self.goal / 0.5).ceil() as u32;
        self.reached = false;
        vector[0] = self.goal - self.x;
        Ok(())
    }
    fn step(&mut self, action: &[f32], vector: &mut [f32], _: &mut [u8]) -> Result<Step, EnvError> {
        ficl_core::env::check_action(action, 1)?;
        let before = (self.goal - self.x).abs();
        self.x += action[0].clamp(-1.0, 1.0) * 0.5;
        self.t += 1;
        let d = (self.goal - self.x).abs();
        self.reached = d < 0.25;
        vector[0] = self.goal - self.x;
        Ok(Step {
            reward: before - d,
            terminated: self.reached,
            truncated: !self.reached && self.t >= self.tmax,
        })
    }
    fn time_limit(&self) -> u32 {
        self.tmax
    }
    fn goal_reached(&self) -> bool {
        self.reached
    }
    fn save_episode(&self) -> Result<Vec<u8>, EnvError> {
        let words = [self.x.to_bits(), self.goal.to_bits(), self.t, self.tmax];
        Ok(words.iter().flat_map(|w| w.to_le_bytes()).collect())
    }
    fn restore_episode(
        &mut self,
        bytes: &[u8],
        vector: &mut [f32],
        _: &mut [u8],
    ) -> Result<(), EnvError> {
        let word = |k: usize| u32::from_le_bytes(bytes[4 * k..4 * k + 4].try_into().unwrap());
        self.x = f32::from_bits(word(0));
        self.goal = f32::from_bits(word(1));
        self.t = word(2);
        self.tmax = word(3);
        self.reached = false;
        vector[0] = self.goal - self.x;
        Ok(())
    }
}

/// A student whose gain `w` moves towards 1 at every update (so evaluations improve).
pub(crate) struct NudgeStudent {
    w: f32,
    rng: ChaCha8Rng,
    recorded: usize,
    /// Fail the update with this number (1-based) with a NaN error.
    pub(crate) fail_at: Option<u64>,
    /// Raise the stop flag after this many updates.
    pub(crate) stop_after: Option<(u64, Arc<AtomicBool>)>,
    /// Keep `w` where it is (a policy that never changes: evaluations differ only by episodes).
    pub(crate) frozen: bool,
    updates: u64,
}

impl NudgeStudent {
    pub(crate) fn new(seed: u64) -> Self {
        NudgeStudent {
            w: 0.0,
            rng: ChaCha8Rng::seed_from_u64(seed),
            recorded: 0,
            fail_at: None,
            stop_after: None,
            frozen: false,
            updates: 0,
        }
    }
}

impl Student for NudgeStudent {
    fn act(&mut self, vectors: &[f32], _: &[u8], n: usize, deterministic: bool) -> Result<Act> {
        let mut act = Act::default();
        for v in &vectors[..n] {
            let noise = if deterministic {
                0.0
            } else {
                0.3 * (self.rng.random::<f32>() - 0.5)
            };
            let u = self.w * v + noise;
            act.actions.push(u.clamp(-1.0, 1.0));
            act.samples.push(u);
            act.log_probs.push(0.0);
            act.values.push(0.0);
        }
        Ok(act)
    }
    fn record(&mut self, _: usize, step: &StepRecord) -> Result<()> {
        assert_eq!(step.vector.len(), 1);
        self.recorded += 1;
        Ok(())
    }
    fn cut(&mut self, _: usize, _: &[f32], _: &[u8]) -> Result<()> {
        Ok(())
    }
    fn update(&mut self, progress: f64) -> Result<UpdateMetrics> {
        assert!((0.0..=1.0).contains(&progress));
        if self.fail_at == Some(self.updates + 1) {
            bail!("non-finite value in policy_loss (epoch 0, minibatch 0); update abandoned");
        }
        self.updates += 1;
        if !self.frozen {
            self.w += 0.3 * (1.0 - self.w);
        }
        self.recorded = 0;
        if let Some((k, flag)) = &self.stop_after {
            if self.updates >= *k {
                flag.store(true, Ordering::Relaxed);
            }
        }
        Ok(UpdateMetrics {
            policy_loss: self.w as f64,
            ..UpdateMetrics::default()
        })
    }
    fn to_bytes(&self) -> Result<Vec<u8>> {
        let mut b = self.w.to_le_bytes().to_vec();
        b.extend_from_slice(&self.rng.get_word_pos().to_le_bytes());
        b.extend_from_slice(&self.updates.to_le_bytes());
        Ok(b)
    }
    fn load_bytes(&mut self, bytes: &[u8]) -> Result<()> {
        self.w = f32::from_le_bytes(bytes[0..4].try_into()?);
        self.rng
            .set_word_pos(u128::from_le_bytes(bytes[4..20].try_into()?));
        self.updates = u64::from_le_bytes(bytes[20..28].try_into()?);
        Ok(())
    }
}

pub(crate) fn config(budget: Budget, fixed: bool) -> ExperimentConfig {
    let mut sample = std::collections::BTreeMap::new();
    sample.insert("LF1".to_string(), 0.001);
    sample.insert("HF".to_string(), 0.005);
    ExperimentConfig {
        run: RunConfig {
            method: "ficl".into(),
            seed: 3,
            budget,
            eval_every: 2,
            eval_every_train_s: None,
            eval_every_env_steps: None,
            eval_episodes: 3,
            heldout_episodes: 0,
            blind_training: false,
            init_checkpoint: None,
            num_envs: 2,
            schedule: Schedule::Iteration,
            min_steps_per_iteration: Some(20),
            rollout_steps: None,
            threads: 1,
            cost_regime: match fixed {
                true => CostRegime::Table(FixedCost {
                    sample_s_per_step: sample,
                    update_s_per_step: 0.0001,
                }),
                false => CostRegime::Measured,
            },
            teacher_cost: Default::default(),
            progress: false,
            device: ficl_agent::ComputeDevice::Cpu,
        },
        curriculum: CurriculumConfig {
            difficulties: vec!["near".into(), "far".into()],
            fidelities: vec!["LF1".into(), "HF".into()],
            target: None,
        },
        teacher: TeacherConfig::default(),
        drone: Default::default(),
        render: Default::default(),
        network: Default::default(),
        ppo: Default::default(),
    }
}

pub(crate) fn setup(config: ExperimentConfig, student: NudgeStudent) -> RunSetup<LineEnv> {
    let curriculum = Curriculum::from_config(&config.curriculum).unwrap();
    let teacher = build_teacher(&config.teacher, &curriculum).unwrap();
    let tasks: Vec<Task> = curriculum.tasks().collect();
    RunSetup {
        config,
        config_name: "unit".into(),
        curriculum,
        teacher,
        student: Box::new(student),
        make_envs: Box::new(move |n| Ok((0..n).map(|_| LineEnv::new(tasks.clone())).collect())),
    }
}

/// Moves a test config to the episode schedule with `rollout_steps` steps per environment (the
/// iteration schedule's knob dropped, as a user config must).
pub(crate) fn on_episode_schedule(cfg: &mut ExperimentConfig, rollout_steps: i64) {
    cfg.run.schedule = Schedule::Episode;
    cfg.run.rollout_steps = Some(rollout_steps);
    cfg.run.min_steps_per_iteration = None;
}
