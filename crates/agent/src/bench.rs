//! Timings for `ficl bench agent`: network inference and training-step cost, and end-to-end
//! learner throughput (batched rollout inference + PPO updates; no environment or renderer —
//! observations are random). Returns numbers; printing is the cli's job. Never used in tests
//! as assertions: the machines are noisy.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use ficl_core::env::ObsSpec;

use crate::agent::{Agent, ComputeDevice};
use crate::config::{NetworkConfig, PpoConfig};
use crate::error::AgentError;
use crate::rollout::{Rollout, Transition};

/// Median milliseconds of `reps` calls after `warm` warm-up calls.
fn median_ms(
    warm: usize,
    reps: usize,
    mut f: impl FnMut() -> Result<(), AgentError>,
) -> Result<f64, AgentError> {
    for _ in 0..warm {
        f()?;
    }
    let mut v = Vec::with_capacity(reps);
    for _ in 0..reps.max(1) {
        let t = Instant::now();
        f()?;
        v.push(t.elapsed().as_secs_f64() * 1e3);
    }
    v.sort_by(|a, b| a.total_cmp(b));
    Ok(v[v.len() / 2])
}

/// Random observations for `n` environments.
fn random_obs(spec: ObsSpec, n: usize, rng: &mut impl Rng) -> (Vec<f32>, Vec<u8>) {
    let v = (0..n * spec.vector_len)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let img = (0..n * spec.image_len()).map(|_| rng.random()).collect();
    (v, img)
}

/// A rollout of `steps` steps of `n` environments, acting with `agent`; episodes of random
/// length end by termination or truncation, and every segment is cut at the end.
fn collect(
    agent: &mut Agent,
    spec: ObsSpec,
    n: usize,
    steps: usize,
    rng: &mut impl Rng,
) -> Result<Rollout, AgentError> {
    let a = agent.action_dim();
    let (vl, il) = (spec.vector_len, spec.image_len());
    let mut r = Rollout::new(spec, a);
    for _ in 0..steps {
        let (v, img) = random_obs(spec, n, rng);
        let out = agent.act(&v, &img, n, false)?;
        for e in 0..n {
            let end: f32 = rng.random();
            let (vo, io) = (&v[e * vl..(e + 1) * vl], &img[e * il..(e + 1) * il]);
            r.push(
                e,
                &Transition {
                    vector: vo,
                    image: io,
                    sample: &out.samples[e * a..(e + 1) * a],
                    log_prob: out.log_probs[e],
                    value: out.values[e],
                    reward: rng.random_range(-1.0..1.0),
                    terminated: end < 0.01,
                    truncated: (0.01..0.02).contains(&end),
                    final_vector: vo,
                    final_image: io,
                },
            )?;
        }
    }
    let (v, img) = random_obs(spec, n, rng);
    for e in 0..n {
        r.cut(e, &v[e * vl..(e + 1) * vl], &img[e * il..(e + 1) * il])?;
    }
    Ok(r)
}

/// Cost of one network.
#[derive(Clone, Debug)]
pub struct NetworkTimings {
    pub mflop_per_frame: f64,
    pub params: usize,
    /// Median ms of one `act` call at batch 1, at `envs_batch` (the number of environments a
    /// training run acts for at once) and at 16.
    pub infer_b1_ms: f64,
    pub envs_batch: usize,
    pub infer_envs_ms: f64,
    pub infer_b16_ms: f64,
    /// ms per PPO minibatch step of 64 samples (forward, backward, clip, Adam), measured as an
    /// update of 8 minibatches of 64 divided by 8.
    pub train_b64_ms: f64,
}

/// Time `network` on observations `spec` (`reps` repetitions of each measurement); inference
/// is also timed at batch `envs_batch`.
pub fn time_network(
    network: &NetworkConfig,
    spec: ObsSpec,
    action_dim: usize,
    reps: usize,
    envs_batch: usize,
    device: ComputeDevice,
) -> Result<NetworkTimings, AgentError> {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let ppo = PpoConfig {
        update_epochs: 1,
        minibatch_size: 64,
        ..Default::default()
    };
    let mut agent = Agent::new_on(network, &ppo, spec, action_dim, 0, device)?;
    let (v1, i1) = random_obs(spec, 1, &mut rng);
    let infer_b1_ms = median_ms(3, reps * 4, || agent.act(&v1, &i1, 1, false).map(|_| ()))?;
    let eb = envs_batch.max(1);
    let (ve, ie) = random_obs(spec, eb, &mut rng);
    let infer_envs_ms = median_ms(2, reps * 2, || agent.act(&ve, &ie, eb, false).map(|_| ()))?;
    let (v16, i16) = random_obs(spec, 16, &mut rng);
    let infer_b16_ms = median_ms(2, reps, || agent.act(&v16, &i16, 16, false).map(|_| ()))?;
    let r = collect(&mut agent, spec, 16, 32, &mut rng)?; // 512 samples = 8 minibatches of 64
    let mut mbs = 1;
    let update_ms = median_ms(1, reps.div_ceil(4).max(2), || {
        mbs = agent.update(&r, 0.0)?.minibatches;
        Ok(())
    })?;
    Ok(NetworkTimings {
        mflop_per_frame: agent.flops_per_frame() as f64 / 1e6,
        params: agent.num_params(),
        infer_b1_ms,
        envs_batch: eb,
        infer_envs_ms,
        infer_b16_ms,
        train_b64_ms: update_ms / mbs as f64,
    })
}

/// The shape of a learner run: `iterations` timed iterations (after one warm-up) of
/// `num_envs × steps_per_env` samples each.
#[derive(Clone, Copy, Debug)]
pub struct LearnerRun {
    pub num_envs: usize,
    pub steps_per_env: usize,
    pub iterations: usize,
}

/// End-to-end learner throughput.
#[derive(Clone, Debug)]
pub struct LearnerThroughput {
    /// Samples per iteration (`num_envs × steps_per_env`) and iterations timed.
    pub samples: usize,
    pub iterations: usize,
    /// Mean seconds per iteration in batched inference while collecting, and in `update`.
    pub rollout_s: f64,
    pub update_s: f64,
    /// `samples / (rollout_s + update_s)`.
    pub samples_per_s: f64,
}

/// Collect `num_envs × steps_per_env` samples with batched `act` and run one `update`, for
/// `iterations` iterations after one warm-up iteration. Random observations: no renderer.
pub fn learner_throughput(
    network: &NetworkConfig,
    ppo: &PpoConfig,
    spec: ObsSpec,
    action_dim: usize,
    run: LearnerRun,
    device: ComputeDevice,
) -> Result<LearnerThroughput, AgentError> {
    let LearnerRun {
        num_envs,
        steps_per_env,
        iterations,
    } = run;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut agent = Agent::new_on(network, ppo, spec, action_dim, 1, device)?;
    let (mut rollout_s, mut update_s) = (0.0, 0.0);
    for it in 0..=iterations {
        let t = Instant::now();
        let r = collect(&mut agent, spec, num_envs, steps_per_env, &mut rng)?;
        let t_roll = t.elapsed().as_secs_f64();
        let t = Instant::now();
        agent.update(&r, it as f64 / (iterations + 1) as f64)?;
        let t_upd = t.elapsed().as_secs_f64();
        if it > 0 {
            rollout_s += t_roll;
            update_s += t_upd;
        }
    }
    let its = iterations.max(1) as f64;
    let (rollout_s, update_s) = (rollout_s / its, update_s / its);
    let samples = num_envs * steps_per_env;
    Ok(LearnerThroughput {
        samples,
        iterations,
        rollout_s,
        update_s,
        samples_per_s: samples as f64 / (rollout_s + update_s),
    })
}

/// The matrix-product ceiling the learner's GFLOP/s is judged against: GFLOP/s of one
/// `size × size` by `size × size` f32 product on `device`, median of `reps` after a warm-up,
/// with `threads` rayon threads (burn-flex hands large products to gemm's rayon threading, so
/// the pool's size is the number of cores it uses).
pub fn sgemm_gflops(
    size: usize,
    reps: usize,
    threads: usize,
    device: ComputeDevice,
) -> Result<f64, AgentError> {
    let dev = device.device()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| AgentError::Device(format!("a {threads}-thread pool: {e}")))?;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut random = || {
        let v: Vec<f32> = (0..size * size)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        burn::tensor::Tensor::<2>::from_data(burn::tensor::TensorData::new(v, [size, size]), &dev)
    };
    let (a, b) = (random(), random());
    let ms = pool.install(|| {
        median_ms(1, reps, || {
            // Reading one value back waits for the product (and is all a lazy backend runs).
            let _ = a.clone().matmul(b.clone()).slice([0..1, 0..1]).into_data();
            Ok(())
        })
    })?;
    Ok(2.0 * (size as f64).powi(3) / (ms * 1e-3) / 1e9)
}
