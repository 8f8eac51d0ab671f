//! `ficl bench agent`: the student's cost on the CPU (or, with `--device`, a GPU) — inference ms at batch 1, at the number
//! of environments of a default run (`--batch`, 8 as in configs/base.toml) and at 16, and PPO
//! train ms per minibatch of 64 for the default and the IMPALA networks (beside their MFLOP per
//! frame), then end-to-end learner throughput of the default network: batched rollout inference
//! and PPO updates with the default `[ppo]` table, on random images (no renderer, no physics).
//!
//! The last two lines are machine-readable: `learner: <N> samples/s` and
//! `train_step_b64: <ms> ms`. Figures are printed, never asserted: shared machines are noisy.

use anyhow::{Context, Result};
use ficl_agent::bench::{learner_throughput, time_network, LearnerRun};
use ficl_agent::{ComputeDevice, NetworkConfig, ObsSpec, PpoConfig};
use ficl_drone::{ACTION_LEN, OBS_LEN};

#[derive(clap::Args)]
pub struct BenchAgentArgs {
    /// Image height and width in pixels.
    #[arg(long, default_value_t = 64)]
    size: usize,
    /// Repetitions per timing (medians are reported).
    #[arg(long, default_value_t = 12)]
    reps: usize,
    /// Inference batch timed besides 1 and 16: `run.num_envs` of the default config.
    #[arg(long, default_value_t = 8)]
    batch: usize,
    /// Environments acting in one batch during the learner run.
    #[arg(long, default_value_t = 16)]
    envs: usize,
    /// Steps per environment per learner iteration.
    #[arg(long, default_value_t = 64)]
    steps: usize,
    /// Learner iterations timed (after one warm-up iteration).
    #[arg(long, default_value_t = 3)]
    iterations: usize,
    /// Skip the (slow) IMPALA network timings.
    #[arg(long)]
    skip_impala: bool,
    /// Where the network runs: flex (burn's CPU backend), wgpu or cuda (each needs ficl built
    /// with that cargo feature).
    #[arg(long, value_enum, default_value_t = Device::Flex)]
    device: Device,
}

/// `--device`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Device {
    Flex,
    Wgpu,
    Cuda,
}

impl Device {
    fn compute(self) -> ComputeDevice {
        match self {
            Device::Flex => ComputeDevice::Cpu,
            Device::Wgpu => ComputeDevice::Wgpu,
            Device::Cuda => ComputeDevice::Cuda,
        }
    }

    fn describe(self) -> &'static str {
        match self {
            Device::Flex => "burn flex CPU",
            Device::Wgpu => "burn wgpu (default adapter)",
            Device::Cuda => "burn cuda (device 0)",
        }
    }
}

pub fn run(args: BenchAgentArgs) -> Result<()> {
    let spec = ObsSpec {
        vector_len: OBS_LEN,
        image: Some((args.size, args.size)),
        planes: Default::default(),
    };
    let device = args.device.compute();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "ficl-agent at {0}×{0} RGB + {OBS_LEN} state values, {ACTION_LEN} actions; {2}, \
         {cores} cores (shared machines are noisy); medians of {1} runs",
        args.size,
        args.reps,
        args.device.describe()
    );
    println!(
        "{:<8} {:>11} {:>9} {:>12} {:>12} {:>13} {:>13}",
        "network",
        "MFLOP/frame",
        "params",
        "infer b1 ms",
        format!("infer b{} ms", args.batch.max(1)),
        "infer b16 ms",
        "train b64 ms"
    );
    let mut nets = vec![("default", NetworkConfig::default())];
    if !args.skip_impala {
        nets.push(("impala", NetworkConfig::impala()));
    }
    let mut default_train = 0.0;
    for (name, net) in &nets {
        let t = time_network(net, spec, ACTION_LEN, args.reps, args.batch, device)
            .with_context(|| format!("timing the {name} network"))?;
        println!(
            "{:<8} {:>11.2} {:>9} {:>12.2} {:>12.2} {:>13.2} {:>13.1}",
            name,
            t.mflop_per_frame,
            t.params,
            t.infer_b1_ms,
            t.infer_envs_ms,
            t.infer_b16_ms,
            t.train_b64_ms
        );
        if *name == "default" {
            default_train = t.train_b64_ms;
        }
    }
    let ppo = PpoConfig::default();
    let l = learner_throughput(
        &NetworkConfig::default(),
        &ppo,
        spec,
        ACTION_LEN,
        LearnerRun {
            num_envs: args.envs,
            steps_per_env: args.steps,
            iterations: args.iterations,
        },
        device,
    )
    .context("timing the learner")?;
    println!(
        "learner run: default network and [ppo] ({} epochs × minibatch {}), {} envs × {} steps = {} \
         samples an iteration, mean of {} iterations: rollout inference {:.2} s + update {:.2} s",
        ppo.update_epochs,
        ppo.minibatch_size,
        args.envs,
        args.steps,
        l.samples,
        l.iterations,
        l.rollout_s,
        l.update_s
    );
    println!("learner: {:.0} samples/s", l.samples_per_s);
    println!("train_step_b64: {default_train:.1} ms");
    Ok(())
}
