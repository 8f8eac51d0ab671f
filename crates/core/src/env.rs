//! The `Env` contract: an environment that writes its observations into caller-owned buffers.
//!
//! An environment here is a task-parameterised MDP: `reset` starts an episode of a given
//! [`TaskId`] with randomness drawn from a caller-supplied RNG, `step` advances it by one action.
//! Neither allocates: the caller owns the observation buffers (a vector of `f32` and, when the
//! [`ObsSpec`] says so, a camera image: RGB `u8`, optionally followed by depth and segmentation
//! planes), so a vectorised runner can hand out slices of one flat
//! batch. `terminated` (the MDP reached a terminal state) is kept apart from `truncated` (the
//! time limit cut the episode), because bootstrapping differs. This file knows no drone, no image
//! content and no tensor library; running many environments at once is [`crate::vec_env`]'s job.

use rand::RngCore;

use crate::task::TaskId;

/// Shape of one observation: a vector of `vector_len` `f32`s and optionally a camera image.
///
/// The image is one byte buffer of `image_len()` bytes: the RGB frame (`height · width · 3`
/// `u8`, row-major), then, when [`ImagePlanes`] says so, a depth plane (`height · width` `f32`,
/// little-endian, metres) and a segmentation plane (`height · width` `u8` classes), in that
/// order. RGB alone (the default) is the buffer it always was.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ObsSpec {
    /// Number of `f32` values in the observation vector.
    pub vector_len: usize,
    /// Image `(height, width)`. `None`: the environment produces no image and expects an
    /// empty image buffer.
    pub image: Option<(usize, usize)>,
    /// The planes the image carries after RGB (none without an image).
    pub planes: ImagePlanes,
}

/// Camera planes an image carries after its RGB frame (see [`ObsSpec`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ImagePlanes {
    /// Metres along each pixel's ray to its first hit (`f32`).
    pub depth: bool,
    /// A class per pixel (`u8`).
    pub segmentation: bool,
}

impl ImagePlanes {
    /// RGB alone.
    pub const RGB: Self = Self {
        depth: false,
        segmentation: false,
    };

    /// Bytes per pixel of the image buffer: 3 of RGB, 4 of depth, 1 of segmentation.
    pub fn bytes_per_pixel(&self) -> usize {
        3 + 4 * self.depth as usize + self.segmentation as usize
    }
}

impl ObsSpec {
    /// Bytes in one image (`h · w · bytes_per_pixel`), 0 when there is no image.
    pub fn image_len(&self) -> usize {
        self.image
            .map_or(0, |(h, w)| h * w * self.planes.bytes_per_pixel())
    }

    /// Bytes of the RGB frame at the start of the image (`h · w · 3`), 0 without an image.
    pub fn rgb_len(&self) -> usize {
        self.image.map_or(0, |(h, w)| h * w * 3)
    }

    /// Where the depth plane lies in the image buffer, when there is one.
    pub fn depth_bytes(&self) -> Option<std::ops::Range<usize>> {
        let (h, w) = self.image?;
        let start = self.rgb_len();
        self.planes.depth.then(|| start..start + 4 * h * w)
    }

    /// Where the segmentation plane lies in the image buffer, when there is one.
    pub fn segmentation_bytes(&self) -> Option<std::ops::Range<usize>> {
        let (h, w) = self.image?;
        let start = self.rgb_len() + 4 * h * w * self.planes.depth as usize;
        self.planes.segmentation.then(|| start..start + h * w)
    }
}

/// What one step reports besides the observation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    pub reward: f32,
    /// The MDP reached a terminal state (for the drone: the goal); do not bootstrap past it.
    pub terminated: bool,
    /// The time limit ended the episode; the state itself was not terminal.
    pub truncated: bool,
}

impl Step {
    /// The episode is over (terminated or truncated); the next call must be `reset`.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// Why an environment refused a call. These are caller bugs, reported instead of corrupting state.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// An action component was NaN or infinite; the state was left unchanged.
    #[error("action component {component} is not finite (got {value})")]
    NonFiniteAction { component: usize, value: f32 },
    /// The action slice has the wrong length.
    #[error("action has {got} components, expected {expected}")]
    ActionLen { expected: usize, got: usize },
    /// `reset` was asked for a task this environment was not built with.
    #[error("task {0} is not in this environment's task table")]
    UnknownTask(TaskId),
    /// `reset` was asked for a fidelity index its camera was not built with.
    #[error("fidelity index {fidelity} is out of range (the camera has {levels} levels)")]
    UnknownFidelity { fidelity: usize, levels: usize },
    /// `step` was called before the first `reset` or after the episode ended.
    #[error("step called without an episode in progress (call reset first)")]
    NotReset,
    /// The environment cannot save or restore an episode in progress.
    #[error("this environment does not support saving an episode in progress")]
    SnapshotUnsupported,
    /// `restore_episode` was given bytes that `save_episode` of this environment did not write.
    #[error("episode snapshot is malformed (expected {expected} bytes, got {got})")]
    BadSnapshot { expected: usize, got: usize },
}

/// An episodic environment with caller-owned observation buffers.
///
/// Contract:
/// - `vector.len() == obs_spec().vector_len` and `image.len() == obs_spec().image_len()` on every
///   call (implementations may panic otherwise: that is a programming error, not a runtime one);
/// - `reset` draws every random number of the episode from `rng` (so runs are reproducible from
///   the RNG alone) and writes the first observation;
/// - `step` is deterministic given the state and the action, writes the observation after the
///   step, and never allocates; a non-finite action is an [`EnvError::NonFiniteAction`] and
///   leaves the state unchanged;
/// - after a step with `terminated || truncated`, [`Env::time_limit`] and [`Env::goal_reached`]
///   still describe the episode that just ended, until the next `reset`.
pub trait Env: Send {
    fn obs_spec(&self) -> ObsSpec;
    /// Number of `f32` components in one action.
    fn action_len(&self) -> usize;
    /// Start an episode of `task`, writing its first observation.
    fn reset(
        &mut self,
        task: TaskId,
        rng: &mut dyn RngCore,
        vector: &mut [f32],
        image: &mut [u8],
    ) -> Result<(), EnvError>;
    /// Apply one action, writing the observation after the step.
    fn step(
        &mut self,
        action: &[f32],
        vector: &mut [f32],
        image: &mut [u8],
    ) -> Result<Step, EnvError>;
    /// Time limit `Tmax` of the current episode, in steps (`u32::MAX` if it has none).
    fn time_limit(&self) -> u32;
    /// Whether the current (or just ended) episode reached its goal.
    fn goal_reached(&self) -> bool;
    /// The episode in progress as bytes, so that a checkpoint can continue it exactly (a
    /// runner whose episodes span its checkpoints needs this to resume bit for bit). The
    /// default: not supported.
    fn save_episode(&self) -> Result<Vec<u8>, EnvError> {
        Err(EnvError::SnapshotUnsupported)
    }
    /// Continues an episode written by [`Env::save_episode`] (of an environment built with the
    /// same config), writing its current observation: afterwards the environment behaves as the
    /// one that was saved.
    fn restore_episode(
        &mut self,
        _bytes: &[u8],
        _vector: &mut [f32],
        _image: &mut [u8],
    ) -> Result<(), EnvError> {
        Err(EnvError::SnapshotUnsupported)
    }
}

/// Check an action for length and finiteness: the shared first line of every `Env::step`.
pub fn check_action(action: &[f32], expected_len: usize) -> Result<(), EnvError> {
    if action.len() != expected_len {
        return Err(EnvError::ActionLen {
            expected: expected_len,
            got: action.len(),
        });
    }
    match action.iter().position(|a| !a.is_finite()) {
        Some(component) => Err(EnvError::NonFiniteAction {
            component,
            value: action[component],
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_len_is_h_w_3_plus_the_planes_and_they_follow_rgb_in_order() {
        let mut spec = ObsSpec {
            vector_len: 8,
            image: Some((4, 5)),
            planes: Default::default(),
        };
        assert_eq!((spec.image_len(), spec.rgb_len()), (60, 60));
        assert_eq!(
            (spec.depth_bytes(), spec.segmentation_bytes()),
            (None, None)
        );
        spec.planes.depth = true;
        assert_eq!(spec.image_len(), 60 + 80);
        assert_eq!(spec.depth_bytes(), Some(60..140));
        spec.planes.segmentation = true;
        assert_eq!(spec.image_len(), 60 + 80 + 20);
        assert_eq!(spec.segmentation_bytes(), Some(140..160));
        spec.planes.depth = false;
        assert_eq!(spec.segmentation_bytes(), Some(60..80));
        let spec = ObsSpec {
            vector_len: 8,
            image: None,
            planes: Default::default(),
        };
        assert_eq!((spec.image_len(), spec.depth_bytes()), (0, None));
    }

    #[test]
    fn check_action_names_the_first_bad_component() {
        assert_eq!(check_action(&[0.0, 1.0], 2), Ok(()));
        assert_eq!(
            check_action(&[0.0, f32::INFINITY, f32::NAN], 3),
            Err(EnvError::NonFiniteAction {
                component: 1,
                value: f32::INFINITY
            })
        );
        assert_eq!(
            check_action(&[0.0], 2),
            Err(EnvError::ActionLen {
                expected: 2,
                got: 1
            })
        );
        let msg = check_action(&[f32::NAN], 1).unwrap_err().to_string();
        assert_eq!(msg, "action component 0 is not finite (got NaN)");
    }

    #[test]
    fn done_is_terminated_or_truncated() {
        let s = |terminated, truncated| Step {
            reward: 0.0,
            terminated,
            truncated,
        };
        assert!(!s(false, false).done());
        assert!(s(true, false).done());
        assert!(s(false, true).done());
    }
}
