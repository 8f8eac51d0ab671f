//! The two curriculum schedules of docs/method.md §8.1 on a synthetic student, counted in environment
//! steps: what `ficl teacher bench` runs each teacher on.
//!
//! - **iteration** (the thesis schedule): each outer iteration the teacher picks one task and
//!   every one of the `num_envs` environments runs whole episodes of it — one each, or as many
//!   as it takes for all of them together to reach `min_steps_per_iteration` (episodes of one
//!   task all have the same length here, so every environment runs the same number); the
//!   teacher observes the mean of those returns and the task's cost per step.
//! - **episode**: an outer iteration is `num_envs × rollout_steps` steps; every environment draws
//!   its own task from the teacher at each reset, in environment order; episodes run on across
//!   iterations; after the iteration the teacher observes, for each task that finished at least
//!   one episode in it (in task-id order), the mean return of those episodes and the task's cost
//!   per step.
//!
//! The student is [`SyntheticStudent`] on the *world* curriculum (every difficulty × fidelity);
//! a teacher may choose among a subset of its fidelities (HF TSCL: the HF tasks). An episode of
//! difficulty `d` lasts `episodes.steps[d]` steps and returns `return_scale · e(x) + σ_d · N(0, 1)`
//! with `σ_d = episodes.noise[d]`, `e(x)` the task's noise-free return at the policy of the
//! iteration (the update comes after the rollout), so the mean of `n` episodes has noise `σ_d/√n`.
//! Practice accrues per step trained: `steps / practice_steps` units to the task (and transfer
//! to the others) at the end of each iteration. Each iteration draws one cost per step for every
//! task (the student's `cost_noise`); the run's cost is `Σ steps · (cost per step + update_cost)`
//! and a run ends after the iteration that reaches the budget.
//!
//! Randomness: the teacher's draws and the student's noise use two streams of one seed, so a
//! seed fixes a run and two teachers on the same seed see the same noise sequence for as long
//! as they draw the same number of values. Nothing here depends on threads.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::synthetic::{gaussian, SyntheticStudent};
use ficl_core::curriculum::{ConfigError, Curriculum};
pub use ficl_core::schedule::Schedule;
use ficl_core::schedule::{
    DEFAULT_MIN_STEPS_PER_ITERATION, DEFAULT_NUM_ENVS, DEFAULT_ROLLOUT_STEPS,
};
use ficl_core::task::TaskId;
use ficl_core::teacher::{Outcome, Teacher};

/// The `[schedule]` table of a bench config: the vectorised environment's shape, with the
/// names and defaults (`ficl_core::schedule`) of the run config's `[run]` fields of the same
/// meaning.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScheduleConfig {
    /// Schedule of the entries that do not name one (default `episode`).
    pub kind: Schedule,
    /// Environments stepped together, ≥ 1 (default 8, as `run.num_envs`).
    pub num_envs: usize,
    /// Episode schedule: steps every environment takes per iteration, ≥ 1 (default 128, as
    /// `run.rollout_steps`: an iteration is 8 × 128 = 1024 steps).
    pub rollout_steps: u64,
    /// Iteration schedule: no new episode starts once the iteration holds this many steps, ≥ 1
    /// (default 2048, as `run.min_steps_per_iteration`).
    pub min_steps_per_iteration: u64,
}

impl Default for ScheduleConfig {
    fn default() -> Self {
        Self {
            kind: Schedule::Episode,
            num_envs: DEFAULT_NUM_ENVS,
            rollout_steps: DEFAULT_ROLLOUT_STEPS,
            min_steps_per_iteration: DEFAULT_MIN_STEPS_PER_ITERATION,
        }
    }
}

/// The `[episodes]` table of a bench config: what an episode of each difficulty looks like.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeConfig {
    /// Steps of one episode per difficulty, each ≥ 1 (one per difficulty; no default).
    pub steps: Vec<u64>,
    /// Standard deviation of one episode's return per difficulty, in return units, each ≥ 0
    /// (one per difficulty; no default).
    pub noise: Vec<f64>,
    /// Return of a mastered task (the learnable range; returns are `return_scale · e(x)` plus
    /// noise), finite and > 0 (default 1).
    pub return_scale: f64,
    /// Environment steps of training that make one unit of practice, > 0 (default 2048: one
    /// episode-schedule iteration of 8 × 256 steps on one task is one unit, as one iteration is
    /// in `ficl teacher sim`).
    pub practice_steps: f64,
    /// Cost per step trained of the update, whatever the task, ≥ 0 (default 0). Charged to the
    /// run's cost, not shown to the teacher (its cost is the rollout's, as in the runner).
    pub update_cost: f64,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            steps: Vec::new(),
            noise: Vec::new(),
            return_scale: 1.0,
            practice_steps: 2048.0,
            update_cost: 0.0,
        }
    }
}

fn err(field: &str, problem: String) -> ConfigError {
    ConfigError::new(field, problem)
}

impl ScheduleConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        let counts = [
            ("num_envs", self.num_envs as u64),
            ("rollout_steps", self.rollout_steps),
            ("min_steps_per_iteration", self.min_steps_per_iteration),
        ];
        for (field, v) in counts {
            if v == 0 {
                return Err(err(
                    &format!("schedule.{field}"),
                    "must be >= 1 (got 0)".into(),
                ));
            }
        }
        Ok(())
    }
}

impl EpisodeConfig {
    /// Checks every range; `n_difficulties` is the length `steps` and `noise` must have.
    pub fn validate(&self, n_difficulties: usize) -> Result<(), ConfigError> {
        for (field, len) in [("steps", self.steps.len()), ("noise", self.noise.len())] {
            if len != n_difficulties {
                return Err(err(
                    &format!("episodes.{field}"),
                    format!("must have {n_difficulties} entries, one per difficulty (got {len})"),
                ));
            }
        }
        if let Some(i) = self.steps.iter().position(|&s| s == 0) {
            return Err(err(
                &format!("episodes.steps[{i}]"),
                "must be >= 1 (got 0)".into(),
            ));
        }
        if let Some((i, v)) = self
            .noise
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
        {
            return Err(err(
                &format!("episodes.noise[{i}]"),
                format!("must be finite and >= 0 (got {v})"),
            ));
        }
        let positive = [
            ("return_scale", self.return_scale),
            ("practice_steps", self.practice_steps),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(err(
                    &format!("episodes.{field}"),
                    format!("must be finite and > 0 (got {v})"),
                ));
            }
        }
        if !(self.update_cost.is_finite() && self.update_cost >= 0.0) {
            return Err(err(
                "episodes.update_cost",
                format!("must be finite and >= 0 (got {})", self.update_cost),
            ));
        }
        Ok(())
    }
}

/// One run's setting: the world, its student, the schedule and when to stop.
#[derive(Clone, Debug)]
pub struct RunSpec<'a> {
    pub world: &'a Curriculum,
    pub student: &'a SyntheticStudent,
    pub episodes: &'a EpisodeConfig,
    pub schedule: &'a ScheduleConfig,
    pub kind: Schedule,
    /// The run ends after the iteration whose cumulative cost reaches this.
    pub budget: f64,
    /// … or after this many iterations.
    pub max_iterations: u64,
    /// The cost per step the teacher is told also carries the update's share (`update_cost`):
    /// the wall-clock cost of a trained sample (`run.teacher_cost = "sampling_and_update"`).
    /// Otherwise it is the sampling cost alone, the thesis' s(a).
    pub teacher_sees_update: bool,
}

/// What one outer iteration left behind.
#[derive(Clone, Debug, PartialEq)]
pub struct IterationRecord {
    /// Cumulative cost at the end of the iteration.
    pub cost: f64,
    /// Decisions (teacher samples) per teacher task made in the iteration.
    pub decisions: Vec<u32>,
    /// Outcomes the teacher observed after the iteration.
    pub observations: u32,
    /// Noise-free return of every teacher task after the iteration's update, in [0, 1].
    pub returns: Vec<f64>,
    /// Noise-free return of the world's target task after the update, in [0, 1].
    pub target_return: f64,
}

/// A whole run: the noise-free returns before training, then one record per iteration.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    pub initial_returns: Vec<f64>,
    pub iterations: Vec<IterationRecord>,
}

/// A vectorised environment's slot: its teacher task and the steps left in its episode.
#[derive(Clone, Copy, Debug)]
struct Slot {
    task: TaskId,
    left: u64,
}

/// Runs `teacher` (over the world tasks `tasks`: teacher task id `i` is world task `tasks[i]`)
/// on a fresh copy of the spec's student until the budget is spent. `seed` fixes the run.
pub fn run(spec: &RunSpec, teacher: &mut dyn Teacher, tasks: &[TaskId], seed: u64) -> Trace {
    let mut teacher_rng = ChaCha8Rng::seed_from_u64(seed);
    let mut noise_rng = ChaCha8Rng::seed_from_u64(seed);
    noise_rng.set_stream(1);
    let mut run = Run {
        spec,
        tasks,
        student: spec.student.clone(),
        noise_rng,
    };
    let initial_returns = run.returns();
    let n = tasks.len();
    let mut slots: Vec<Slot> = Vec::new();
    if spec.kind == Schedule::Episode {
        slots = (0..spec.schedule.num_envs)
            .map(|_| {
                let task = teacher.sample(&mut teacher_rng);
                Slot {
                    task,
                    left: run.episode_steps(task),
                }
            })
            .collect();
    }
    let mut iterations: Vec<IterationRecord> = Vec::new();
    let mut cost = 0.0;
    for i in 0..spec.max_iterations {
        let mut it = Iteration::new(n);
        if spec.kind == Schedule::Iteration {
            let task = teacher.sample(&mut teacher_rng);
            it.decisions[task.0] += 1;
            let steps = run.episode_steps(task);
            let envs = spec.schedule.num_envs as u64;
            let rounds = spec.schedule.min_steps_per_iteration.div_ceil(envs * steps);
            for _ in 0..envs * rounds {
                it.steps[task.0] += steps;
                it.finish_episode(task, run.episode_return(task));
            }
        } else {
            // The initial draws count as decisions of the first iteration.
            if i == 0 {
                for s in &slots {
                    it.decisions[s.task.0] += 1;
                }
            }
            for slot in &mut slots {
                let mut left = spec.schedule.rollout_steps;
                while left > 0 {
                    let take = left.min(slot.left);
                    it.steps[slot.task.0] += take;
                    left -= take;
                    slot.left -= take;
                    if slot.left == 0 {
                        it.finish_episode(slot.task, run.episode_return(slot.task));
                        slot.task = teacher.sample(&mut teacher_rng);
                        it.decisions[slot.task.0] += 1;
                        slot.left = run.episode_steps(slot.task);
                    }
                }
            }
        }
        cost += run.end_iteration(&it, i, teacher);
        iterations.push(IterationRecord {
            cost,
            decisions: it.decisions,
            observations: it.counts.iter().filter(|&&c| c > 0).count() as u32,
            returns: run.returns(),
            target_return: run.student.true_return(spec.world.target()),
        });
        if cost >= spec.budget {
            break;
        }
    }
    Trace {
        initial_returns,
        iterations,
    }
}

/// One iteration's tallies per teacher task.
struct Iteration {
    decisions: Vec<u32>,
    steps: Vec<u64>,
    sums: Vec<f64>,
    counts: Vec<u32>,
}

impl Iteration {
    fn new(n: usize) -> Self {
        Self {
            decisions: vec![0; n],
            steps: vec![0; n],
            sums: vec![0.0; n],
            counts: vec![0; n],
        }
    }

    fn finish_episode(&mut self, task: TaskId, episode_return: f64) {
        self.sums[task.0] += episode_return;
        self.counts[task.0] += 1;
    }
}

/// The student side of a run.
struct Run<'a> {
    spec: &'a RunSpec<'a>,
    tasks: &'a [TaskId],
    student: SyntheticStudent,
    noise_rng: ChaCha8Rng,
}

impl Run<'_> {
    fn difficulty(&self, task: TaskId) -> usize {
        let world = self.tasks[task.0];
        self.spec.world.task(world).expect("world task").difficulty
    }

    fn episode_steps(&self, task: TaskId) -> u64 {
        self.spec.episodes.steps[self.difficulty(task)]
    }

    fn episode_return(&mut self, task: TaskId) -> f64 {
        let e = self.student.true_return(self.tasks[task.0]);
        let sigma = self.spec.episodes.noise[self.difficulty(task)];
        self.spec.episodes.return_scale * e + sigma * gaussian(&mut self.noise_rng)
    }

    fn returns(&self) -> Vec<f64> {
        self.tasks
            .iter()
            .map(|&w| self.student.true_return(w))
            .collect()
    }

    /// Draws the iteration's costs, feeds the teacher, trains the student; returns the cost.
    fn end_iteration(&mut self, it: &Iteration, i: u64, teacher: &mut dyn Teacher) -> f64 {
        let episodes = self.spec.episodes;
        let rng: &mut dyn RngCore = &mut self.noise_rng;
        let costs: Vec<f64> = self
            .tasks
            .iter()
            .map(|&w| self.student.draw_cost(w, rng))
            .collect();
        let mut units = vec![0.0; self.spec.world.len()];
        let mut cost = 0.0;
        for (t, &world) in self.tasks.iter().enumerate() {
            let steps = it.steps[t] as f64;
            cost += steps * (costs[t] + episodes.update_cost);
            units[world.0] += steps / episodes.practice_steps;
            if it.counts[t] > 0 {
                teacher.observe(&Outcome {
                    task: TaskId(t),
                    iteration: i,
                    mean_return: it.sums[t] / it.counts[t] as f64,
                    cost: if self.spec.teacher_sees_update {
                        costs[t] + episodes.update_cost
                    } else {
                        costs[t]
                    },
                });
            }
        }
        self.student.practise(&units);
        cost
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::StudentConfig;
    use ficl_core::curriculum::CurriculumConfig;
    use ficl_core::teacher::{build_teacher, TeacherConfig};

    /// Records every outcome and samples a fixed cycle of tasks.
    struct Recorder {
        n: usize,
        next: usize,
        seen: Vec<Outcome>,
    }

    impl Recorder {
        fn new(n: usize) -> Self {
            Self {
                n,
                next: 0,
                seen: Vec::new(),
            }
        }
    }

    impl Teacher for Recorder {
        fn name(&self) -> &'static str {
            "recorder"
        }
        fn n_tasks(&self) -> usize {
            self.n
        }
        fn sample(&mut self, _: &mut dyn RngCore) -> TaskId {
            self.next += 1;
            TaskId((self.next - 1) % self.n)
        }
        fn observe(&mut self, outcome: &Outcome) {
            self.seen.push(*outcome);
        }
        fn probabilities(&self) -> Vec<f64> {
            vec![1.0 / self.n as f64; self.n]
        }
        fn q_values(&self) -> Vec<f64> {
            vec![0.0; self.n]
        }
        fn costs(&self) -> Vec<f64> {
            vec![1.0; self.n]
        }
    }

    /// The 3×3 world with costs 1, 2, 4 per fidelity (no cost noise) and episodes of 100, 300,
    /// 1000 steps with per-episode noise `noise`.
    struct Fixture {
        world: Curriculum,
        student: SyntheticStudent,
        episodes: EpisodeConfig,
        schedule: ScheduleConfig,
    }

    impl Fixture {
        fn new(noise: f64, schedule: ScheduleConfig) -> Self {
            let world = Curriculum::from_config(&CurriculumConfig::ficl()).unwrap();
            let cfg = StudentConfig {
                costs: vec![1.0, 2.0, 4.0],
                ..StudentConfig::default()
            };
            let student = SyntheticStudent::new(&cfg, &world).unwrap();
            let episodes = EpisodeConfig {
                steps: vec![100, 300, 1000],
                noise: vec![noise; 3],
                ..EpisodeConfig::default()
            };
            Self {
                world,
                student,
                episodes,
                schedule,
            }
        }

        fn spec(&self, kind: Schedule, budget: f64, max_iterations: u64) -> RunSpec<'_> {
            RunSpec {
                teacher_sees_update: false,
                world: &self.world,
                student: &self.student,
                episodes: &self.episodes,
                schedule: &self.schedule,
                kind,
                budget,
                max_iterations,
            }
        }
    }

    #[test]
    fn the_teacher_is_told_the_update_share_only_when_asked() {
        let schedule = ScheduleConfig {
            kind: Schedule::Episode,
            num_envs: 2,
            rollout_steps: 250,
            min_steps_per_iteration: 1,
        };
        let mut f = Fixture::new(0.0, schedule);
        f.episodes.update_cost = 0.5;
        let tasks: Vec<TaskId> = (0..3).map(TaskId).collect();
        let told = |sees: bool| {
            let spec = RunSpec {
                teacher_sees_update: sees,
                ..f.spec(Schedule::Episode, f64::INFINITY, 3)
            };
            let mut t = Recorder::new(3);
            let trace = run(&spec, &mut t, &tasks, 0);
            (t.seen.iter().map(|o| o.cost).collect::<Vec<f64>>(), trace)
        };
        let (sampling, a) = told(false);
        let (with_update, b) = told(true);
        assert!(!sampling.is_empty());
        for (s, w) in sampling.iter().zip(&with_update) {
            assert!((w - s - 0.5).abs() < 1e-12, "told {w}, sampling {s}");
        }
        // What the run is charged does not change, only what the teacher hears.
        let costs = |t: &Trace| t.iterations.iter().map(|i| i.cost).collect::<Vec<f64>>();
        assert_eq!(costs(&a), costs(&b));
    }

    #[test]
    fn episode_schedule_by_hand() {
        // 2 envs × 250 steps; the recorder deals tasks 0, 1, 2, 0, 1, 2, … (near/LF1, mid/LF1,
        // far/LF1: episodes of 100, 300, 1000 steps).
        let schedule = ScheduleConfig {
            kind: Schedule::Episode,
            num_envs: 2,
            rollout_steps: 250,
            min_steps_per_iteration: 1,
        };
        let f = Fixture::new(0.0, schedule);
        let spec = f.spec(Schedule::Episode, f64::INFINITY, 2);
        let tasks: Vec<TaskId> = (0..3).map(TaskId).collect();
        let mut t = Recorder::new(3);
        let trace = run(&spec, &mut t, &tasks, 0);
        // Iteration 0: env 0 starts task 0 (100 steps) → done at 100, draws 2 (1000 steps),
        // runs 150 of it. Env 1 starts task 1 (300 steps), runs 250. One finished episode
        // (task 0); decisions: 0 and 1 at the start, then 2.
        let it0 = &trace.iterations[0];
        assert_eq!(it0.decisions, vec![1, 1, 1]);
        assert_eq!(it0.observations, 1);
        // Cost: 100·1 + 150·1 + 250·1 (all LF1, no cost noise).
        assert_eq!(it0.cost, 500.0);
        // Iteration 1: env 0 runs 250 more of task 2 (400 of 1000); env 1 finishes task 1
        // after 50 steps, draws 0 (100 steps) → done, draws 1, runs 100 of it.
        let it1 = &trace.iterations[1];
        assert_eq!(it1.decisions, vec![1, 1, 0]);
        assert_eq!(it1.observations, 2);
        assert_eq!(it1.cost, 1000.0);
        let seen: Vec<(usize, u64)> = t.seen.iter().map(|o| (o.task.0, o.iteration)).collect();
        assert_eq!(seen, vec![(0, 0), (0, 1), (1, 1)]);
        // Noise 0: the reported return is the task's noise-free return at that iteration's
        // policy, before the update (0 for everything at iteration 0).
        assert_eq!(t.seen[0].mean_return, 0.0);
        assert!(t.seen[1].mean_return > 0.0);
    }

    #[test]
    fn iteration_schedule_and_mean_noise() {
        // min_steps_per_iteration 1: one episode per environment.
        let schedule = ScheduleConfig {
            num_envs: 16,
            min_steps_per_iteration: 1,
            ..ScheduleConfig::default()
        };
        let f = Fixture::new(0.5, schedule);
        // Tasks 0 (near/LF1) and 4 (mid/LF2) alternately: 50 iterations of each reach the
        // budget exactly.
        let budget = 16.0 * (100.0 + 300.0 * 2.0) * 50.0;
        let tasks = [TaskId(0), TaskId(4)];
        let trace = run(
            &f.spec(Schedule::Iteration, budget, 10_000),
            &mut Recorder::new(2),
            &tasks,
            3,
        );
        assert_eq!(trace.iterations.len(), 100);
        assert!(trace.iterations.iter().all(|r| r.observations == 1));
        // The first outcome of each task is at return 0: its noise is the mean of 16 episodes,
        // σ/4. Over many seeds its standard deviation is 0.5/4.
        let firsts: Vec<f64> = (0..400)
            .map(|seed| {
                let mut t = Recorder::new(2);
                run(
                    &f.spec(Schedule::Iteration, budget, 1),
                    &mut t,
                    &tasks,
                    seed,
                );
                t.seen[0].mean_return
            })
            .collect();
        let sd = (firsts.iter().map(|x| x * x).sum::<f64>() / 400.0).sqrt();
        assert!((sd / 0.125 - 1.0).abs() < 0.1, "{sd}");
    }

    #[test]
    fn iteration_schedule_runs_whole_episodes_up_to_the_minimum() {
        // 4 envs, at least 1000 steps: near episodes of 100 steps need 3 rounds (1200 steps),
        // far ones (1000 steps) one round (4000 steps).
        let schedule = ScheduleConfig {
            num_envs: 4,
            min_steps_per_iteration: 1000,
            ..ScheduleConfig::default()
        };
        let f = Fixture::new(0.0, schedule);
        let spec = f.spec(Schedule::Iteration, f64::INFINITY, 2);
        let trace = run(&spec, &mut Recorder::new(2), &[TaskId(0), TaskId(2)], 0);
        let costs: Vec<f64> = trace.iterations.iter().map(|r| r.cost).collect();
        assert_eq!(costs, vec![1200.0, 5200.0], "LF1 costs 1 per step");
        assert_eq!(trace.iterations[0].decisions, vec![1, 0]);
        assert_eq!(trace.iterations[1].decisions, vec![0, 1]);
    }

    #[test]
    fn same_seed_same_trace_and_several_tasks_per_iteration() {
        let f = Fixture::new(0.1, ScheduleConfig::default());
        let spec = f.spec(Schedule::Episode, 2e5, 10_000);
        let tasks: Vec<TaskId> = (0..9).map(TaskId).collect();
        let cfg = TeacherConfig {
            floor: 0.1,
            ..TeacherConfig::default()
        };
        let go = |seed| {
            let mut t = build_teacher(&cfg, &f.world).unwrap();
            run(&spec, t.as_mut(), &tasks, seed)
        };
        let a = go(5);
        assert_eq!(a, go(5));
        assert_ne!(a, go(6));
        // Many tasks per iteration: the teacher gets more than one outcome per iteration.
        let obs: u32 = a.iterations.iter().map(|r| r.observations).sum();
        assert!(obs as f64 > 1.5 * a.iterations.len() as f64, "{obs}");
        let last = a.iterations.last().unwrap();
        assert!(last.cost >= 2e5 && a.iterations[a.iterations.len() - 2].cost < 2e5);
    }
}
