"""Stable-Baselines3 PPO (``MultiInputPolicy``) on the FICL drone with its camera.

The environments are ``ficl.sb3.make_vec``: one Rust vector of N drones, stepped and rendered
in parallel, handed to SB3 as its own ``VecEnv`` (no ``DummyVecEnv``, no subprocesses). SB3 puts
its NatureCNN on the image and an MLP on the 8-value state, and transposes the image to
channels-first itself. python/tests/test_examples.py runs it for a few steps where SB3 and torch
are installed and skips it, saying so, where they are not (CI keeps torch out: several GB); see
python/README.md for the measured samples/s.

    pip install ./python stable-baselines3
    python examples/python/sb3_ppo.py --timesteps 20000

It prints SB3's usual training table (``rollout/ep_rew_mean`` comes from the vector's episode
statistics) and, at the end, the samples per second of wall clock (sampling + learning).
"""

import argparse
import time

import ficl.sb3
from stable_baselines3 import PPO


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--timesteps", type=int, default=20_000)
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--image-size", type=int, default=64)
    p.add_argument("--difficulty", default="near")
    p.add_argument("--fidelity", default="LF1")
    p.add_argument("--n-steps", type=int, default=128, help="rollout steps per environment")
    p.add_argument("--batch-size", type=int, default=256)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=0, help="environment threads (0: one per core)")
    p.add_argument("--tensorboard-log", default=None, help="a directory for SB3's TensorBoard logs")
    args = p.parse_args()

    env = ficl.sb3.make_vec(
        difficulty=args.difficulty,
        fidelity=args.fidelity,
        num_envs=args.num_envs,
        image_size=args.image_size,
        seed=args.seed,
        threads=args.threads,
    )
    model = PPO(
        "MultiInputPolicy",
        env,
        n_steps=args.n_steps,
        batch_size=args.batch_size,
        seed=args.seed,
        device="cpu",
        verbose=1,
        tensorboard_log=args.tensorboard_log,
    )
    start = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    secs = time.perf_counter() - start
    print(
        f"{model.num_timesteps} samples in {secs:.1f} s = {model.num_timesteps / secs:,.0f} samples/s "
        f"({args.num_envs} envs, {args.image_size}x{args.image_size}, {args.difficulty}/{args.fidelity})"
    )


if __name__ == "__main__":
    main()
