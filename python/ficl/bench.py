"""``python -m ficl.bench``: steps per second of ``ficl.make_vec`` per fidelity level.

Random actions from a pre-drawn table (so the RNG is not what is measured), ``num_envs``
sub-environments with ``image_size`` cameras, through the full Python API (action checks, fresh
numpy observations, info dicts). ``ficl bench env --camera`` runs the same rendering VecEnv from
Rust, so the two figures side by side show what the Python layer costs. Figures are printed,
never asserted: shared machines are noisy.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import ficl


def measure(fidelity: str, args: argparse.Namespace) -> tuple[float, int]:
    """Environment steps per second and the episodes finished, for one fidelity level."""
    env = ficl.make_vec(
        difficulty=args.difficulty,
        fidelity=fidelity,
        num_envs=args.num_envs,
        image_size=args.image_size,
        seed=3,
        threads=args.threads,
    )
    rng = np.random.default_rng(1)
    table = rng.uniform(-1.0, 1.0, (16, args.num_envs, ficl.ACTION_LEN)).astype(np.float32)
    env.reset(seed=3)
    for i in range(args.warmup):
        env.step(table[i % 16])
    iterations = max(1, args.steps // args.num_envs)
    episodes = 0
    start = time.perf_counter()
    for i in range(iterations):
        _, _, terminated, truncated, _ = env.step(table[i % 16])
        episodes += int(np.count_nonzero(terminated | truncated))
    secs = time.perf_counter() - start
    env.close()
    return iterations * args.num_envs / secs, episodes


def main(argv=None) -> None:
    p = argparse.ArgumentParser(prog="python -m ficl.bench", description=__doc__.split("\n")[0])
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--image-size", type=int, default=64)
    p.add_argument("--threads", type=int, default=0, help="0: one per core")
    p.add_argument("--difficulty", default="far")
    p.add_argument("--fidelities", default="LF1,LF2,HF")
    p.add_argument("--steps", type=int, default=32_000, help="environment steps per fidelity")
    p.add_argument("--warmup", type=int, default=50, help="vector steps before timing")
    args = p.parse_args(argv)
    cores = os.cpu_count() or 1
    print(
        f"ficl.make_vec: {args.num_envs} envs, {args.image_size}x{args.image_size} camera, "
        f"difficulty {args.difficulty}, threads {args.threads or cores} ({cores} available cores; "
        "shared machines are noisy)"
    )
    for fidelity in args.fidelities.split(","):
        rate, episodes = measure(fidelity, args)
        print(
            f"{fidelity}: {rate:,.0f} env steps/s ({rate / args.num_envs:,.0f} vector steps/s, "
            f"{episodes} episodes)"
        )


if __name__ == "__main__":
    main()
