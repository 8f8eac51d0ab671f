//! Rollout storage: what the runner collected for one PPO update.
//!
//! An outer iteration holds whole episodes (ARCHITECTURE.md), so environments contribute different
//! numbers of steps. Steps are pushed per environment; each environment's consecutive steps form
//! a *segment* (possibly spanning several episodes). Two observations are kept beside the steps
//! so that [`crate::Agent::update`] can bootstrap values, batched, with the current network:
//! - at a **truncated** step, the final observation of the episode (before the auto-reset);
//! - where a segment is **cut mid-episode** ([`Rollout::cut`]), the next observation.
//!
//! A terminated step needs neither. Observations are stored raw (the agent normalises them with
//! the statistics it acted with). Nothing here touches tensors.

use ficl_core::env::ObsSpec;

use crate::error::AgentError;

/// One environment step as the runner saw it.
#[derive(Clone, Copy, Debug)]
pub struct Transition<'a> {
    /// Observation the action was chosen from (`vector_len` values, `h·w·3` image bytes).
    pub vector: &'a [f32],
    pub image: &'a [u8],
    /// The Gaussian sample `u` (`ActOutput::samples`), not the clipped/squashed action.
    pub sample: &'a [f32],
    /// `ActOutput::log_probs` and `ActOutput::values` for this environment.
    pub log_prob: f32,
    pub value: f32,
    /// Raw environment reward (the agent scales it).
    pub reward: f32,
    pub terminated: bool,
    pub truncated: bool,
    /// When `truncated` (and not `terminated`): the episode's final observation, to bootstrap
    /// from. Ignored (may be empty) otherwise.
    pub final_vector: &'a [f32],
    pub final_image: &'a [u8],
}

/// A run of consecutive steps of one environment.
#[derive(Clone, Debug)]
pub(crate) struct Segment {
    pub env: usize,
    /// Indices into the step arrays, in time order.
    pub steps: Vec<usize>,
    /// Index into the bootstrap observations when the segment was cut mid-episode.
    pub cut: Option<usize>,
}

/// Variable-length per-environment segments for one PPO update.
#[derive(Clone, Debug)]
pub struct Rollout {
    pub(crate) spec: ObsSpec,
    pub(crate) action_dim: usize,
    pub(crate) vectors: Vec<f32>,
    pub(crate) images: Vec<u8>,
    pub(crate) samples: Vec<f32>,
    pub(crate) log_probs: Vec<f32>,
    pub(crate) values: Vec<f32>,
    pub(crate) rewards: Vec<f32>,
    pub(crate) terminated: Vec<bool>,
    pub(crate) truncated: Vec<bool>,
    /// Per step: index into the bootstrap observations (truncated steps only).
    pub(crate) final_obs: Vec<Option<usize>>,
    pub(crate) boot_vectors: Vec<f32>,
    pub(crate) boot_images: Vec<u8>,
    n_boot: usize,
    pub(crate) segments: Vec<Segment>,
    /// Per environment: its open segment, if any.
    open: Vec<Option<usize>>,
}

impl Rollout {
    /// Empty storage for observations of shape `spec` and actions of `action_dim` components.
    pub fn new(spec: ObsSpec, action_dim: usize) -> Self {
        Self {
            spec,
            action_dim,
            vectors: Vec::new(),
            images: Vec::new(),
            samples: Vec::new(),
            log_probs: Vec::new(),
            values: Vec::new(),
            rewards: Vec::new(),
            terminated: Vec::new(),
            truncated: Vec::new(),
            final_obs: Vec::new(),
            boot_vectors: Vec::new(),
            boot_images: Vec::new(),
            n_boot: 0,
            segments: Vec::new(),
            open: Vec::new(),
        }
    }

    /// Observation shape this rollout holds.
    pub fn spec(&self) -> ObsSpec {
        self.spec
    }

    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// Number of steps stored.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// Number of segments (runs of consecutive steps of one environment).
    pub fn num_segments(&self) -> usize {
        self.segments.len()
    }

    /// Forget everything, keeping the allocations.
    pub fn clear(&mut self) {
        self.vectors.clear();
        self.images.clear();
        self.samples.clear();
        self.log_probs.clear();
        self.values.clear();
        self.rewards.clear();
        self.terminated.clear();
        self.truncated.clear();
        self.final_obs.clear();
        self.boot_vectors.clear();
        self.boot_images.clear();
        self.n_boot = 0;
        self.segments.clear();
        self.open.clear();
    }

    fn check(&self, what: &str, got: usize, expected: usize) -> Result<(), AgentError> {
        if got != expected {
            return Err(AgentError::Shape {
                what: what.to_string(),
                expected,
                got,
            });
        }
        Ok(())
    }

    fn check_obs(&self, what: &str, vector: &[f32], image: &[u8]) -> Result<(), AgentError> {
        self.check(
            &format!("{what} vector"),
            vector.len(),
            self.spec.vector_len,
        )?;
        self.check(&format!("{what} image"), image.len(), self.spec.image_len())
    }

    /// Append one step of environment `env`. It continues `env`'s open segment or starts one.
    pub fn push(&mut self, env: usize, t: &Transition) -> Result<(), AgentError> {
        self.check_obs("transition", t.vector, t.image)?;
        self.check("transition sample", t.sample.len(), self.action_dim)?;
        let needs_final = t.truncated && !t.terminated;
        if needs_final {
            self.check_obs("truncated transition final", t.final_vector, t.final_image)?;
        }
        let idx = self.rewards.len();
        self.vectors.extend_from_slice(t.vector);
        self.images.extend_from_slice(t.image);
        self.samples.extend_from_slice(t.sample);
        self.log_probs.push(t.log_prob);
        self.values.push(t.value);
        self.rewards.push(t.reward);
        self.terminated.push(t.terminated);
        self.truncated.push(t.truncated);
        let fin = needs_final.then(|| self.push_boot(t.final_vector, t.final_image));
        self.final_obs.push(fin);
        if self.open.len() <= env {
            self.open.resize(env + 1, None);
        }
        match self.open[env] {
            Some(s) => self.segments[s].steps.push(idx),
            None => {
                self.open[env] = Some(self.segments.len());
                self.segments.push(Segment {
                    env,
                    steps: vec![idx],
                    cut: None,
                });
            }
        }
        Ok(())
    }

    fn push_boot(&mut self, vector: &[f32], image: &[u8]) -> usize {
        self.boot_vectors.extend_from_slice(vector);
        self.boot_images.extend_from_slice(image);
        self.n_boot += 1;
        self.n_boot - 1
    }

    /// Close environment `env`'s open segment. When its last step did not end the episode,
    /// `next_vector`/`next_image` (the observation after that step) is kept to bootstrap the
    /// value; after a terminated or truncated step they are ignored (may be empty). A later push
    /// for `env` starts a new segment. No open segment: nothing happens.
    pub fn cut(
        &mut self,
        env: usize,
        next_vector: &[f32],
        next_image: &[u8],
    ) -> Result<(), AgentError> {
        let Some(s) = self.open.get(env).copied().flatten() else {
            return Ok(());
        };
        let last = *self.segments[s].steps.last().unwrap_or(&0);
        if !(self.terminated[last] || self.truncated[last]) {
            self.check_obs("cut next", next_vector, next_image)?;
            let b = self.push_boot(next_vector, next_image);
            self.segments[s].cut = Some(b);
        }
        self.open[env] = None;
        Ok(())
    }

    /// Number of stored bootstrap observations.
    pub(crate) fn num_boot(&self) -> usize {
        self.n_boot
    }

    /// Every segment must end in a terminated/truncated step or a cut with an observation.
    pub(crate) fn check_complete(&self) -> Result<(), AgentError> {
        if self.is_empty() {
            return Err(AgentError::Rollout("no steps to learn from".into()));
        }
        for seg in &self.segments {
            let last = *seg.steps.last().unwrap_or(&0);
            if !(self.terminated[last] || self.truncated[last] || seg.cut.is_some()) {
                return Err(AgentError::Rollout(format!(
                    "environment {}'s segment ends mid-episode without a bootstrap observation \
                     (call Rollout::cut with the next observation)",
                    seg.env
                )));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> ObsSpec {
        ObsSpec {
            vector_len: 2,
            image: Some((1, 1)),
            planes: Default::default(),
        }
    }

    fn t<'a>(v: &'a [f32], img: &'a [u8], term: bool, trunc: bool) -> Transition<'a> {
        Transition {
            vector: v,
            image: img,
            sample: &[0.0],
            log_prob: 0.0,
            value: 0.0,
            reward: 1.0,
            terminated: term,
            truncated: trunc,
            final_vector: v,
            final_image: img,
        }
    }

    #[test]
    fn segments_follow_environments_and_bootstraps_are_kept() {
        let mut r = Rollout::new(spec(), 1);
        let (v, img) = ([1.0, 2.0], [1u8, 2, 3]);
        r.push(0, &t(&v, &img, false, false)).unwrap();
        r.push(1, &t(&v, &img, false, true)).unwrap();
        r.push(0, &t(&v, &img, true, false)).unwrap();
        r.push(1, &t(&v, &img, false, false)).unwrap();
        assert_eq!(r.len(), 4);
        assert_eq!(r.num_segments(), 2);
        assert_eq!(r.segments[0].steps, vec![0, 2]);
        assert_eq!(r.segments[1].steps, vec![1, 3]);
        assert!(r.check_complete().is_err(), "env 1 is open mid-episode");
        r.cut(1, &[5.0, 6.0], &[7, 8, 9]).unwrap();
        r.cut(0, &[], &[]).unwrap(); // after a termination: no observation needed
        r.check_complete().unwrap();
        assert_eq!(r.num_boot(), 2);
        assert_eq!(r.final_obs[1], Some(0));
        assert_eq!(r.segments[1].cut, Some(1));
        assert_eq!(&r.boot_vectors[2..], &[5.0, 6.0]);
        // A push after a cut starts a new segment.
        r.push(1, &t(&v, &img, true, false)).unwrap();
        assert_eq!(r.num_segments(), 3);
        r.clear();
        assert!(r.is_empty() && r.num_segments() == 0);
    }

    #[test]
    fn wrong_lengths_are_errors_naming_the_field() {
        let mut r = Rollout::new(spec(), 1);
        let e = r.push(0, &t(&[1.0], &[1, 2, 3], false, false)).unwrap_err();
        assert_eq!(e.to_string(), "transition vector: expected 2 values, got 1");
        let mut tr = t(&[1.0, 2.0], &[1, 2, 3], false, true);
        tr.final_image = &[];
        assert!(r
            .push(0, &tr)
            .unwrap_err()
            .to_string()
            .contains("final image"));
        assert!(r.is_empty());
    }
}
