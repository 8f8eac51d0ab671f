//! The `Student` seam: what the outer loop needs from a learner, and nothing more.
//!
//! The runner acts in batches, hands every step back as a [`StepRecord`], closes each
//! environment's segment with [`Student::cut`] and calls [`Student::update`] once per outer
//! iteration; checkpoints are opaque bytes. `PpoStudent` (in `ppo_student`) adapts ficl-agent's
//! PPO `Agent` to it; the tests drive the loop with a tiny hand-written student, so the
//! loop's bookkeeping (budgets, logs, checkpoints, resume) is tested in milliseconds.
//!
//! The rule for the seam's types: what crosses it as the learner produces or consumes it is
//! ficl-agent's own type under the seam's name ([`Act`], [`StepRecord`]), so the seam adds no
//! copy of it (the experiment depends on ficl-agent anyway). What [`Student::update`] returns
//! is not the agent's: it is [`UpdateMetrics`], the section of an `iterations.csv` row that the
//! runner logs, owned by `metrics` with the log's types.

use anyhow::Result;
pub use ficl_run_dir::metrics::UpdateMetrics;

/// Actions for a batch of `n` observations (row-major `n · action_len`): `actions` go to the
/// environments, `samples`, `log_probs` and `values` back into the [`StepRecord`]s.
pub use ficl_agent::ActOutput as Act;

/// One environment step as the student must store it.
pub use ficl_agent::Transition as StepRecord;

/// A learner the outer loop can train, evaluate and checkpoint.
pub trait Student {
    /// Act on `n` observations; `deterministic` = the mean action (evaluation).
    fn act(&mut self, vectors: &[f32], images: &[u8], n: usize, deterministic: bool)
        -> Result<Act>;
    /// Store one step of environment `env` for the next update.
    fn record(&mut self, env: usize, step: &StepRecord) -> Result<()>;
    /// Close environment `env`'s run of steps; `next_*` is the observation after its last step,
    /// used to bootstrap when that step did not end the episode.
    fn cut(&mut self, env: usize, next_vector: &[f32], next_image: &[u8]) -> Result<()>;
    /// Learn from everything stored since the last update, then forget it. `progress` is the
    /// fraction of the run's budget already used, in `[0, 1]` (learning-rate annealing).
    fn update(&mut self, progress: f64) -> Result<UpdateMetrics>;
    /// Everything needed to continue training: parameters, optimiser, normalisers, RNG.
    fn to_bytes(&self) -> Result<Vec<u8>>;
    /// Restores [`Student::to_bytes`] output (same architecture).
    fn load_bytes(&mut self, bytes: &[u8]) -> Result<()>;
    /// One line for logs, e.g. parameter count and FLOPs per frame.
    fn describe(&self) -> String {
        String::new()
    }
}
