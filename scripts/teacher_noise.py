#!/usr/bin/env python3
"""Per-episode return noise of each task, estimated from a run's teacher.csv.

Used to calibrate the synthetic student of `ficl teacher bench` (configs/teacher/bench.toml)
from a real run. Each row of teacher.csv is the mean return of `episodes` finished episodes of one
task in one iteration. For two consecutive observations of a task with means x1, x2 over k1, k2
episodes, E[(x2 - x1)^2] = sigma^2 (1/k1 + 1/k2) + drift^2, so
sigma^2 ~ mean((x2 - x1)^2 / (1/k1 + 1/k2)) over-estimates the per-episode spread only by the
learning drift between the two observations (small when they are close). Prints, per task, the
observations, the estimate, and the spread of one iteration's mean over `--episodes-per-iteration`
episodes (the thesis schedule's noise).

    python3 scripts/teacher_noise.py RUN_DIR [--episodes-per-iteration 8]
"""
import argparse
import csv
import math
import os
from collections import defaultdict


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir")
    ap.add_argument("--episodes-per-iteration", type=float, default=8.0)
    args = ap.parse_args()
    rows = defaultdict(list)
    with open(os.path.join(args.run_dir, "teacher.csv")) as f:
        for r in csv.DictReader(f):
            rows[(int(r["task"]), r["difficulty"], r["fidelity"])].append(
                (int(r["iteration"]), int(r["episodes"]), float(r["mean_return"]))
            )
    print("task,difficulty,fidelity,observations,episodes,sigma_episode,sigma_iteration")
    for (task, d, fid), obs in sorted(rows.items()):
        obs.sort()
        terms = [
            (x2 - x1) ** 2 / (1.0 / k1 + 1.0 / k2)
            for (_, k1, x1), (_, k2, x2) in zip(obs, obs[1:])
        ]
        sigma = math.sqrt(sum(terms) / len(terms)) if terms else float("nan")
        eps = sum(k for _, k, _ in obs)
        per_iter = sigma / math.sqrt(args.episodes_per_iteration)
        print(f"{task},{d},{fid},{len(obs)},{eps},{sigma:.5f},{per_iter:.5f}")


if __name__ == "__main__":
    main()
