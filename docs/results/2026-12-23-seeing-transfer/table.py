"""The transfer pilot's tables from its run directories (CSV files only).

python3 docs/results/2026-12-23-seeing-transfer/table.py > docs/results/2026-12-23-seeing-transfer/table.md

Per arm (the near stage's training task) and seed: why the stage stopped, the decisions it
trained, its final periodic success on its own task (trailing mean of 3), and then the final
checkpoint's success on each of the 9 tasks (generalisation.csv, 48 episodes a task): per seed
and the mean over seeds, with a Wilson 95% interval over the seeds' pooled episodes.
"""

import csv
import json
import math
import pathlib

HERE = pathlib.Path(__file__).resolve().parent
RUNS = HERE / "seeing-transfer" / "runs"
ARMS = ["near-lf1", "near-lf2", "near-hf", "near-mix"]
TASKS = [(d, f) for f in ["LF1", "LF2", "HF"] for d in ["near", "mid", "far"]]


def wilson(k, n, z=1.959963984540054):
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (c - h, c + h)


def runs_of(arm):
    return sorted(p for p in RUNS.glob(f"{arm}__*") if (p / "generalisation.csv").is_file())


def seed_of(run):
    return int(run.name.split("__")[2].removeprefix("seed"))


def main():
    print("| arm | seed | stop | decisions | last 3 evals, own task (mean) |")
    print("| --- | --- | --- | --- | --- |")
    for arm in ARMS:
        for run in runs_of(arm):
            s = json.loads((run / "summary.json").read_text())
            evals = list(csv.DictReader(open(run / "eval.csv")))
            last = [float(e["success_rate"]) for e in evals[-3:]]
            print(
                f"| {arm} | {seed_of(run)} | {s['stop_reason']} | {s['totals']['env_steps']} | "
                f"{', '.join(f'{x:.2f}' for x in last)} ({sum(last) / len(last):.2f}) |"
            )
    print()
    print("Final checkpoint's success rate on each task (48 episodes a task and seed): mean over")
    print("seeds [Wilson 95% over the pooled episodes]; per seed below.")
    print()
    print("| arm | " + " | ".join(f"{d}/{f}" for d, f in TASKS) + " |")
    print("| --- |" + " --- |" * len(TASKS))
    per_seed = {}
    for arm in ARMS:
        cells = []
        for d, f in TASKS:
            k = n = 0
            rates = []
            for run in runs_of(arm):
                for row in csv.DictReader(open(run / "generalisation.csv")):
                    if row["difficulty"] == d and row["fidelity"] == f:
                        e = int(row["episodes"])
                        r = float(row["success_rate"])
                        k += round(r * e)
                        n += e
                        rates.append(r)
            per_seed[(arm, d, f)] = rates
            lo, hi = wilson(k, n)
            cells.append(f"{k / n:.2f} [{lo:.2f}, {hi:.2f}]" if n else "–")
        print(f"| {arm} | " + " | ".join(cells) + " |")
    print()
    print("| arm | " + " | ".join(f"{d}/{f}" for d, f in TASKS) + " |")
    print("| --- |" + " --- |" * len(TASKS))
    for arm in ARMS:
        cells = [", ".join(f"{r:.2f}" for r in per_seed[(arm, d, f)]) for d, f in TASKS]
        print(f"| {arm} (seeds {', '.join(str(seed_of(r)) for r in runs_of(arm))}) | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
