//! The one error type of ficl-agent. Every message names the thing that is wrong and, where it
//! helps, the fix; nothing here panics on caller input.

/// Why an agent call failed. The agent's parameters are unchanged whenever one is returned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AgentError {
    /// A configuration value is out of range, naming the field with its table path.
    #[error(transparent)]
    Config(#[from] ficl_core::ConfigError),
    /// A slice or rollout has the wrong length for the agent's observation/action shape.
    #[error("{what}: expected {expected} values, got {got}")]
    Shape {
        what: String,
        expected: usize,
        got: usize,
    },
    /// A rollout cannot be learned from (empty, or a segment lacks its bootstrap observation).
    #[error("rollout: {0}")]
    Rollout(String),
    /// A NaN or infinity appeared during an update; `at` says where (which loss or gradient,
    /// epoch and minibatch). The update was abandoned and the previous parameters kept.
    #[error("non-finite value in {at}; update abandoned, parameters left as before it")]
    NonFinite { at: String },
    /// A checkpoint could not be decoded or belongs to a different network; the message lists
    /// the shapes that differ.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// The requested compute device is not compiled in or not available.
    #[error("device: {0}")]
    Device(String),
}
