//! Synthetic students: learning curves without an agent, to study and tune a teacher in
//! milliseconds (`ficl teacher sim`), and to test the docs/method.md §3 flow.
//!
//! Each task `a = (d, f)` has a *practice* level `x_a`, 0 at the start. Training one iteration on
//! task `b` adds 1 to `x_b` and the transfer `t_d^|Δd| · t_f^|Δf|` to every other task; with
//! forgetting, every task other than `b` first loses the fraction `φ` of its practice. The return
//! of `a` is a logistic curve rescaled to start at 0 and saturate at 1:
//! `e(x) = (σ(k_d (x − m_d)) − σ(−k_d m_d)) / (1 − σ(−k_d m_d))`, with steepness
//! `k_d = rate · rate_decay^d` and midpoint `m_d = midpoint · midpoint_growth^d`, so harder
//! difficulties learn later and slower. The fidelity changes only the cost: `costs[f]` seconds per
//! step, with optional relative noise. The reported mean return is the return *before* the
//! iteration's practice (the rollout runs the current policy), plus Gaussian noise.
//!
//! **Prerequisites** (`prerequisite = p` < 1; default 1, off): a task absorbs only the fraction
//! `p + (1 − p)·e(d − 1, f)` of the practice it gets (its own and transferred), `e(d − 1, f)` the
//! return of the next easier difficulty at its fidelity (1 for the easiest). Without it practice
//! on the target itself is always the best use of a step at its fidelity, so a curriculum over
//! difficulties could never help; with it a hard task learns slowly until the easier one is
//! mastered, the premise of curriculum learning.
//!
//! The model is deliberately simple and knows nothing of drones; the numbers are not meant to
//! predict a real run, only to show how α, β, τ and the window shape the teacher's behaviour.

use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use ficl_core::curriculum::{ConfigError, Curriculum, CurriculumConfig};
use ficl_core::task::{Task, TaskId};
use ficl_core::teacher::{build_teacher, Outcome, Teacher, TeacherConfig};

/// The `[student]` table of a sim config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StudentConfig {
    /// Logistic steepness k of the easiest difficulty, per iteration of practice (> 0; default
    /// 0.2).
    pub rate: f64,
    /// Steepness ratio between consecutive difficulties, in (0, 1] (default 0.7).
    pub rate_decay: f64,
    /// Practice (iterations) at which the easiest task reaches about half its return (> 0;
    /// default 15).
    pub midpoint: f64,
    /// Midpoint ratio between consecutive difficulties, ≥ 1 (default 2).
    pub midpoint_growth: f64,
    /// Practice carried to a task one difficulty away, in [0, 1] (default 0.3).
    pub transfer_difficulty: f64,
    /// Practice carried to a task one fidelity away, in [0, 1] (default 0.7).
    pub transfer_fidelity: f64,
    /// Fraction of practice every untrained task loses per iteration, in [0, 1) (default 0).
    pub forgetting: f64,
    /// Share of its practice a task absorbs while the next easier difficulty (same fidelity)
    /// is unlearnt, in (0, 1] (default 1: no prerequisites; see the module docs).
    pub prerequisite: f64,
    /// Standard deviation of the Gaussian noise on the reported mean return, ≥ 0 (default 0.01).
    pub noise: f64,
    /// Sampling cost per fidelity level, seconds per step (finite, > 0; one per fidelity).
    pub costs: Vec<f64>,
    /// Relative standard deviation of the reported cost, in [0, 0.5] (default 0).
    pub cost_noise: f64,
}

impl Default for StudentConfig {
    fn default() -> Self {
        Self {
            rate: 0.2,
            rate_decay: 0.7,
            midpoint: 15.0,
            midpoint_growth: 2.0,
            transfer_difficulty: 0.3,
            transfer_fidelity: 0.7,
            forgetting: 0.0,
            prerequisite: 1.0,
            noise: 0.01,
            costs: Vec::new(),
            cost_noise: 0.0,
        }
    }
}

fn range_err(field: &str, range: &str, got: f64) -> ConfigError {
    ConfigError::new(
        format!("student.{field}"),
        format!("must be {range} (got {got})"),
    )
}

impl StudentConfig {
    /// Checks every range; `n_fidelities` is the length `costs` must have.
    pub fn validate(&self, n_fidelities: usize) -> Result<(), ConfigError> {
        let checks: [(&str, f64, bool, &str); 10] = [
            (
                "rate",
                self.rate,
                self.rate > 0.0 && self.rate.is_finite(),
                "finite and > 0",
            ),
            (
                "rate_decay",
                self.rate_decay,
                self.rate_decay > 0.0 && self.rate_decay <= 1.0,
                "in (0, 1]",
            ),
            (
                "midpoint",
                self.midpoint,
                self.midpoint > 0.0 && self.midpoint.is_finite(),
                "finite and > 0",
            ),
            (
                "midpoint_growth",
                self.midpoint_growth,
                self.midpoint_growth >= 1.0 && self.midpoint_growth.is_finite(),
                "finite and >= 1",
            ),
            (
                "transfer_difficulty",
                self.transfer_difficulty,
                (0.0..=1.0).contains(&self.transfer_difficulty),
                "in [0, 1]",
            ),
            (
                "transfer_fidelity",
                self.transfer_fidelity,
                (0.0..=1.0).contains(&self.transfer_fidelity),
                "in [0, 1]",
            ),
            (
                "forgetting",
                self.forgetting,
                (0.0..1.0).contains(&self.forgetting),
                "in [0, 1)",
            ),
            (
                "prerequisite",
                self.prerequisite,
                self.prerequisite > 0.0 && self.prerequisite <= 1.0,
                "in (0, 1]",
            ),
            (
                "noise",
                self.noise,
                self.noise >= 0.0 && self.noise.is_finite(),
                "finite and >= 0",
            ),
            (
                "cost_noise",
                self.cost_noise,
                (0.0..=0.5).contains(&self.cost_noise),
                "in [0, 0.5]",
            ),
        ];
        for (field, got, ok, range) in checks {
            if !ok {
                return Err(range_err(field, range, got));
            }
        }
        if self.costs.len() != n_fidelities {
            return Err(ConfigError::new(
                "student.costs",
                format!(
                    "must have {n_fidelities} entries, one per fidelity level (got {})",
                    self.costs.len()
                ),
            ));
        }
        for (i, &c) in self.costs.iter().enumerate() {
            if !(c.is_finite() && c > 0.0) {
                return Err(range_err(&format!("costs[{i}]"), "finite and > 0", c));
            }
        }
        Ok(())
    }
}

/// A synthetic student on a curriculum (see the module docs).
#[derive(Clone, Debug)]
pub struct SyntheticStudent {
    config: StudentConfig,
    curriculum: Curriculum,
    practice: Vec<f64>,
}

fn sigmoid(z: f64) -> f64 {
    1.0 / (1.0 + (-z).exp())
}

/// A standard normal draw (Box–Muller).
pub(crate) fn gaussian(rng: &mut dyn RngCore) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl SyntheticStudent {
    pub fn new(config: &StudentConfig, curriculum: &Curriculum) -> Result<Self, ConfigError> {
        config.validate(curriculum.n_fidelities())?;
        Ok(Self {
            config: config.clone(),
            curriculum: curriculum.clone(),
            practice: vec![0.0; curriculum.len()],
        })
    }

    /// The noise-free return of every task now, in [0, 1].
    pub fn returns(&self) -> Vec<f64> {
        (0..self.practice.len())
            .map(|i| self.true_return(TaskId(i)))
            .collect()
    }

    /// The noise-free return of `task` now.
    pub fn true_return(&self, task: TaskId) -> f64 {
        let t = self.curriculum.task(task).expect("task in range");
        let c = &self.config;
        let k = c.rate * c.rate_decay.powi(t.difficulty as i32);
        let m = c.midpoint * c.midpoint_growth.powi(t.difficulty as i32);
        let base = sigmoid(-k * m);
        ((sigmoid(k * (self.practice[task.0] - m)) - base) / (1.0 - base)).max(0.0)
    }

    /// Trains one iteration on `task` and reports the iteration's `(mean_return, cost)`.
    pub fn train(&mut self, task: TaskId, rng: &mut dyn RngCore) -> (f64, f64) {
        let b = self.curriculum.task(task).expect("task in range");
        let mean_return = self.true_return(task) + self.config.noise * gaussian(rng);
        let cost = self.draw_cost(task, rng);
        let forgetting = self.config.forgetting;
        let absorbed = self.absorbed();
        for a in self.curriculum.tasks() {
            let gain = absorbed[a.id.0] * self.transfer(a, b);
            let x = &mut self.practice[a.id.0];
            if a.id == task {
                *x += gain;
            } else {
                *x = *x * (1.0 - forgetting) + gain;
            }
        }
        (mean_return, cost)
    }

    /// The share of its practice each task absorbs now: `p + (1 − p)·e(d − 1, f)` (1 for the
    /// easiest difficulty, and for every task when `p = 1`).
    fn absorbed(&self) -> Vec<f64> {
        let p = self.config.prerequisite;
        self.curriculum
            .tasks()
            .map(|a| match a.difficulty.checked_sub(1) {
                Some(easier) if p < 1.0 => {
                    let id = self.curriculum.id(easier, a.fidelity).expect("in range");
                    p + (1.0 - p) * self.true_return(id)
                }
                _ => 1.0,
            })
            .collect()
    }

    /// The fraction of practice on task `b` that task `a` gains: `t_d^|Δd| · t_f^|Δf|`.
    fn transfer(&self, a: Task, b: Task) -> f64 {
        let c = &self.config;
        let dd = a.difficulty.abs_diff(b.difficulty) as i32;
        let df = a.fidelity.abs_diff(b.fidelity) as i32;
        c.transfer_difficulty.powi(dd) * c.transfer_fidelity.powi(df)
    }

    /// A measured cost per step of `task`: its fidelity's cost with relative Gaussian noise
    /// `cost_noise`, kept above 1/1000 of the cost.
    pub fn draw_cost(&self, task: TaskId, rng: &mut dyn RngCore) -> f64 {
        let c = &self.config;
        let base_cost = self.base_cost(task);
        (base_cost * (1.0 + c.cost_noise * gaussian(rng))).max(1e-3 * base_cost)
    }

    /// The noise-free cost per step of `task` (its fidelity's `costs` entry).
    pub fn base_cost(&self, task: TaskId) -> f64 {
        let t = self.curriculum.task(task).expect("task in range");
        self.config.costs[t.fidelity]
    }

    /// Adds `units[b]` units of practice on every task `b` at once (a mixed batch): task `a`
    /// keeps the fraction `(1 − φ)^(U − u_a)` of its practice, `U` the units in all, and gains
    /// `absorbed(a) · Σ_b u_b · transfer(a, b)` (transfer 1 to itself; absorbed 1 without
    /// prerequisites). One unit on one task is [`Self::train`]'s update.
    pub fn practise(&mut self, units: &[f64]) {
        let total: f64 = units.iter().sum();
        let forgetting = self.config.forgetting;
        let absorbed = self.absorbed();
        let gains: Vec<f64> = self
            .curriculum
            .tasks()
            .map(|a| {
                absorbed[a.id.0]
                    * self
                        .curriculum
                        .tasks()
                        .filter(|b| units[b.id.0] > 0.0)
                        .map(|b| units[b.id.0] * self.transfer(a, b))
                        .sum::<f64>()
            })
            .collect();
        for (a, gain) in gains.into_iter().enumerate() {
            let kept = (1.0 - forgetting).powf(total - units[a]);
            self.practice[a] = self.practice[a] * kept + gain;
        }
    }
}

/// A `ficl teacher sim` config file: a curriculum, a teacher and a synthetic student.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    /// Seed of the teacher's sampling and the student's noise (default 0).
    #[serde(default)]
    pub seed: u64,
    /// Outer iterations to simulate (≥ 1).
    pub iterations: u64,
    pub curriculum: CurriculumConfig,
    #[serde(default)]
    pub teacher: TeacherConfig,
    pub student: StudentConfig,
}

/// One simulated iteration: the sampled task, what the student reported, and the teacher's
/// Q-values and probabilities *after* observing it (as `ficl teacher replay` prints them).
#[derive(Clone, Debug, PartialEq)]
pub struct SimRow {
    pub iteration: u64,
    pub task: TaskId,
    pub mean_return: f64,
    pub cost: f64,
    pub p: Vec<f64>,
    pub q: Vec<f64>,
}

/// A teacher driving a synthetic student, one iteration per [`Simulation::step`].
pub struct Simulation {
    pub teacher: Box<dyn Teacher + Send>,
    pub student: SyntheticStudent,
    pub curriculum: Curriculum,
    rng: ChaCha8Rng,
    iteration: u64,
}

impl Simulation {
    /// Validates the whole config and builds the simulation.
    pub fn new(config: &SimConfig) -> Result<Self, ConfigError> {
        if config.iterations == 0 {
            return Err(ConfigError::new("iterations", "must be >= 1 (got 0)"));
        }
        let curriculum = Curriculum::from_config(&config.curriculum)?;
        let teacher = build_teacher(&config.teacher, &curriculum)?;
        let student = SyntheticStudent::new(&config.student, &curriculum)?;
        Ok(Self {
            teacher,
            student,
            curriculum,
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            iteration: 0,
        })
    }

    /// Samples a task, trains the student on it, feeds the outcome to the teacher.
    pub fn step(&mut self) -> SimRow {
        let task = self.teacher.sample(&mut self.rng);
        let (mean_return, cost) = self.student.train(task, &mut self.rng);
        let outcome = Outcome {
            task,
            iteration: self.iteration,
            mean_return,
            cost,
        };
        self.teacher.observe(&outcome);
        self.iteration += 1;
        SimRow {
            iteration: outcome.iteration,
            task,
            mean_return,
            cost,
            p: self.teacher.probabilities(),
            q: self.teacher.q_values(),
        }
    }
}

/// Runs `config.iterations` steps.
pub fn simulate(config: &SimConfig) -> Result<Vec<SimRow>, ConfigError> {
    let mut sim = Simulation::new(config)?;
    Ok((0..config.iterations).map(|_| sim.step()).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn student() -> StudentConfig {
        StudentConfig {
            costs: vec![1.0, 2.0, 5.0],
            ..StudentConfig::default()
        }
    }

    #[test]
    fn learning_curves_transfer_and_forgetting() {
        let c = Curriculum::from_config(&CurriculumConfig::ficl()).unwrap();
        let mut s = SyntheticStudent::new(&student(), &c).unwrap();
        assert_eq!(s.returns(), vec![0.0; 9]);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        for _ in 0..20 {
            let (_, cost) = s.train(TaskId(0), &mut rng);
            assert_eq!(cost, 1.0);
        }
        let e = s.returns();
        // Practice 20 on near/LF1, 0.7·20 on near/LF2, 0.3·20 on mid/LF1 …
        assert!(e[0] > e[3] && e[3] > e[6] && e[6] > 0.0, "{e:?}");
        assert!(e[0] > e[1] && e[1] > e[2], "{e:?}");
        assert!(e.iter().all(|v| (0.0..=1.0).contains(v)));
        let mut f = student();
        f.forgetting = 0.1;
        let mut s = SyntheticStudent::new(&f, &c).unwrap();
        for _ in 0..20 {
            s.train(TaskId(0), &mut rng);
        }
        let high = s.true_return(TaskId(0));
        for _ in 0..20 {
            s.train(TaskId(8), &mut rng);
        }
        assert!(
            s.true_return(TaskId(0)) < high - 0.1,
            "forgets untrained tasks"
        );
    }

    /// Units of practice per task id of the 3×3 curriculum, 0 where not listed.
    fn units(on: &[(usize, f64)]) -> Vec<f64> {
        let mut u = vec![0.0; 9];
        for &(task, n) in on {
            u[task] = n;
        }
        u
    }

    #[test]
    fn mixed_practice_by_hand() {
        let c = Curriculum::from_config(&CurriculumConfig::ficl()).unwrap();
        let mut cfg = student();
        cfg.transfer_difficulty = 0.5;
        cfg.transfer_fidelity = 0.25;
        let mut s = SyntheticStudent::new(&cfg, &c).unwrap();
        // 2 units on near/LF1 (id 0), 1 on mid/HF (id 7).
        s.practise(&units(&[(0, 2.0), (7, 1.0)]));
        // near/LF1: 2 + 1·0.5·0.25² = 2.03125; mid/HF: 1 + 2·0.5·0.25² = 1.0625;
        // far/LF2 (id 5): 2·0.25·0.25 + 1·0.5·0.25 = 0.25.
        assert_eq!(s.practice[0], 2.03125);
        assert_eq!(s.practice[7], 1.0625);
        assert_eq!(s.practice[5], 0.25);
        // With forgetting, one unit on one task is train()'s update.
        cfg.forgetting = 0.1;
        let (mut a, mut b) = (
            SyntheticStudent::new(&cfg, &c).unwrap(),
            SyntheticStudent::new(&cfg, &c).unwrap(),
        );
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        for _ in 0..5 {
            a.train(TaskId(4), &mut rng);
            b.practise(&units(&[(4, 1.0)]));
        }
        for (x, y) in a.practice.iter().zip(&b.practice) {
            assert!(
                (x - y).abs() < 1e-12,
                "{:?} vs {:?}",
                a.practice,
                b.practice
            );
        }
    }

    #[test]
    fn prerequisites_slow_a_task_until_the_easier_one_is_learnt() {
        let c = Curriculum::from_config(&CurriculumConfig::ficl()).unwrap();
        let mut cfg = student();
        cfg.prerequisite = 0.25;
        cfg.transfer_difficulty = 0.0;
        cfg.transfer_fidelity = 0.0;
        let mut s = SyntheticStudent::new(&cfg, &c).unwrap();
        // mid/LF1 (id 1) with near/LF1 at e = 0: absorbs 0.25 of each unit.
        s.practise(&units(&[(1, 2.0), (0, 4.0)]));
        assert_eq!(s.practice[1], 0.5);
        assert_eq!(
            s.practice[0], 4.0,
            "the easiest difficulty absorbs everything"
        );
        // Now near/LF1 has a return e0 > 0: mid absorbs 0.25 + 0.75·e0 of a unit.
        let e0 = s.true_return(TaskId(0));
        s.practise(&units(&[(1, 1.0)]));
        assert!((s.practice[1] - (0.5 + 0.25 + 0.75 * e0)).abs() < 1e-15);
        // train() absorbs the same way.
        let mut t = SyntheticStudent::new(&cfg, &c).unwrap();
        t.train(TaskId(4), &mut ChaCha8Rng::seed_from_u64(0));
        assert_eq!(t.practice[4], 0.25);
    }

    #[test]
    fn bad_student_configs() {
        let c = Curriculum::from_config(&CurriculumConfig::ficl()).unwrap();
        let mut s = student();
        s.costs = vec![1.0];
        let e = SyntheticStudent::new(&s, &c).unwrap_err();
        assert_eq!(
            e.to_string(),
            "config field student.costs must have 3 entries, one per fidelity level (got 1)"
        );
        let mut s = student();
        s.forgetting = 1.0;
        let e = SyntheticStudent::new(&s, &c).unwrap_err();
        assert_eq!(
            e.to_string(),
            "config field student.forgetting must be in [0, 1) (got 1)"
        );
    }

    /// docs/method.md §3's flow on a 3×3 curriculum with costs 1:2:5 (FICL window teacher), run on the
    /// shipped example config so that the example is known to show it.
    #[test]
    fn ficl_flow_cheap_first_then_hf_then_uniform() {
        let config: SimConfig =
            toml::from_str(include_str!("../../../configs/teacher/sim-ficl.toml")).unwrap();
        assert_eq!(config.student.costs, vec![1.0, 2.0, 5.0]);
        let rows = simulate(&config).unwrap();
        let hf_share = |from: usize, to: usize| {
            let n = (to - from) as f64;
            rows[from..to]
                .iter()
                .map(|r| r.p[6] + r.p[7] + r.p[8])
                .sum::<f64>()
                / n
        };
        // Uniform would give the 3 HF tasks 1/3.
        let early = hf_share(0, 150);
        let late = hf_share(700, 1000);
        assert!(early < 0.25, "early HF share {early}");
        let early_hf_draws = rows[..150].iter().filter(|r| r.task.0 >= 6).count();
        assert!(early_hf_draws < 150 / 4, "{early_hf_draws} HF draws of 150");
        assert!(late > early + 0.1, "HF share rises: {early} → {late}");
        // Every curve flat at the end: the mean p over the last 100 iterations is near uniform.
        let tail = &rows[rows.len() - 100..];
        for task in 0..9 {
            let p = tail.iter().map(|r| r.p[task]).sum::<f64>() / 100.0;
            assert!(
                (p - 1.0 / 9.0).abs() < 0.03,
                "task {task}: mean p {p} at the end"
            );
        }
        let returns = Simulation::new(&config).map(|mut s| {
            for _ in 0..config.iterations {
                s.step();
            }
            s.student.returns()
        });
        assert!(
            returns.unwrap().iter().all(|&e| e > 0.99),
            "all tasks learnt"
        );
    }

    #[test]
    fn same_seed_same_rows() {
        let config: SimConfig =
            toml::from_str(include_str!("../../../configs/teacher/sim-ficl.toml")).unwrap();
        let config = SimConfig {
            iterations: 200,
            ..config
        };
        assert_eq!(simulate(&config).unwrap(), simulate(&config).unwrap());
        let other = SimConfig {
            seed: 2,
            ..config.clone()
        };
        assert_ne!(simulate(&config).unwrap(), simulate(&other).unwrap());
    }
}
