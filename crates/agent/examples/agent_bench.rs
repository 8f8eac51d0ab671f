//! Quick timing of candidate networks without building the cli:
//! `cargo run -p ficl-agent --release --example agent_bench -- [size] [network-toml] [ppo-toml]`
//! (TOML bodies of the `[network]` / `[ppo]` tables; `impala` for the IMPALA encoder).

use ficl_agent::bench::{learner_throughput, time_network, LearnerRun};
use ficl_agent::{ComputeDevice, NetworkConfig, ObsSpec, PpoConfig};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let size: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(64);
    let net_arg = args.get(2).cloned().unwrap_or_default();
    let net: NetworkConfig = if net_arg == "impala" {
        NetworkConfig::impala()
    } else {
        toml::from_str(&net_arg).expect("network toml")
    };
    let ppo: PpoConfig =
        toml::from_str(args.get(3).map(|s| s.as_str()).unwrap_or("")).expect("ppo toml");
    let spec = ObsSpec {
        vector_len: 8,
        image: Some((size, size)),
        planes: Default::default(),
    };
    let t = time_network(&net, spec, 4, 12, 8, ComputeDevice::Cpu).unwrap();
    println!("{t:?}");
    if net_arg != "impala" {
        let l = learner_throughput(
            &net,
            &ppo,
            spec,
            4,
            LearnerRun {
                num_envs: 16,
                steps_per_env: 64,
                iterations: 2,
            },
            ComputeDevice::Cpu,
        )
        .unwrap();
        println!("learner: {l:?}");
    }
}
