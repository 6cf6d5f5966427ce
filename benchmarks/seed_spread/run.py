"""Spread over seeds at a small budget: the measurement behind ``tests/test_seed_spread.py``.

Bundled OpenCap, four activities of very different length (walking, walking with trunk
sway, sit-to-stand, drop jump: the test's stream, the accuracy benchmark's split), replay at
10 epochs per task with no minimum of steps, scored with the true task after the last one.
Each setting (the estimator's defaults, without the weight decay, with the old default pool,
with both old defaults, two torch threads) is fitted with every seed; for each fit the mean
R² over the four tasks; per setting the standard deviation over all seeds and over the
test's seeds 0-2. The 2-thread setting answers
whether results depend on the torch thread count (``n_threads="auto"`` is 1). Writes
``results.json`` and ``results.md`` beside this file.

Run: ``python benchmarks/seed_spread/run.py`` (about 10 minutes alone).
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from skprospective import TaskIncrementalRegressor
from skprospective._provenance import code_revision
from skprospective.evaluation import benchmark_streams, task_incremental

HERE = Path(__file__).resolve().parent
TASKS = ["walking", "walking_trunk_sway", "sit_to_stand", "drop_jump"]
#: name -> estimator parameters on top of the test's budget.
SETTINGS = {"defaults": {}, "no weight decay": {"weight_decay": 0.0},
            "old default pool (validation)": {"rehearsal_pool": "validation"},
            "old defaults (validation pool, no weight decay)": {"rehearsal_pool": "validation",
                                                               "weight_decay": 0.0},
            "defaults, 2 torch threads": {"n_threads": 2}}
TEST_SEEDS = (0, 1, 2)
BUDGET = {"strategy": "replay", "max_epochs": 10, "min_steps": 0, "recognizer": None}


def fit_once(stream, seed, params):
    start = time.perf_counter()
    estimator = TaskIncrementalRegressor(**BUDGET, random_state=seed, **params)
    r2 = task_incremental(estimator, stream).final["r2"].to_numpy()
    return {"mean_r2": float(r2.mean()), "last_r2": float(r2[-1]),
            "seconds": time.perf_counter() - start}


def render(result):
    lines = ["# Seed spread at a small budget", "",
             "The measurement behind `tests/test_seed_spread.py`. Code "
             f"{result['revision']}, {result['date']}; bundled OpenCap ({', '.join(TASKS)}), "
             f"{result['budget']}, one torch thread unless the setting says 2. Mean R² over "
             "the four tasks after the last one, per seed; sd = standard deviation over "
             "seeds.", "",
             "| setting | mean R² per seed | sd, all seeds | sd, seeds 0-2 (the test's) | "
             "median s per fit |", "|---|---|---|---|---|"]
    for name in dict.fromkeys(r["setting"] for r in result["records"]):
        rows = [r for r in result["records"] if r["setting"] == name]
        means = np.array([r["mean_r2"] for r in rows])
        test = np.array([r["mean_r2"] for r in rows if r["seed"] in TEST_SEEDS])
        lines.append(f"| {name} | {', '.join(f'{m:.3f}' for m in means)} | "
                     f"{means.std(ddof=1):.3f} | {test.std(ddof=1):.3f} | "
                     f"{np.median([r['seconds'] for r in rows]):.0f} |")
    one = {r["seed"]: r["mean_r2"] for r in result["records"] if r["setting"] == "defaults"}
    two = {r["seed"]: r["mean_r2"] for r in result["records"]
           if r["setting"] == "defaults, 2 torch threads"}
    common = sorted(set(one) & set(two))
    if common:
        diff = np.array([two[s] - one[s] for s in common])
        lines += ["", "Same seed, 2 torch threads − 1: mean R² differs by "
                  f"{diff.mean():+.4f} on average (largest |difference| {np.abs(diff).max():.4f},"
                  f" {np.count_nonzero(diff)} of {len(diff)} seeds differ): the same "
                  "`random_state` gives the same model only at the same thread count."]
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=6, help="seeds 0..N-1 (at least 3)")
    parser.add_argument("--out", type=Path, default=HERE)
    parser.add_argument("--report-only", action="store_true",
                        help="rewrite results.md from results.json")
    args = parser.parse_args(argv)
    if args.seeds < 3:
        parser.error("--seeds must be at least 3 (the test uses seeds 0-2)")
    path = args.out / "results.json"
    if not args.report_only:
        torch.set_num_threads(1)
        full = benchmark_streams("opencap")["opencap"]
        stream = {task: full[task] for task in TASKS}
        cells = [(name, seed) for name in SETTINGS for seed in range(args.seeds)]
        records = [{"setting": name, "seed": seed, **fit_once(stream, seed, SETTINGS[name])}
                   for name, seed in tqdm(cells, desc="fits")]
        result = {"revision": code_revision(), "date": time.strftime("%Y-%m-%d %H:%M"),
                  "tasks": TASKS, "budget": ", ".join(f"{k}={v}" for k, v in BUDGET.items()),
                  "settings": SETTINGS, "records": records}
        args.out.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(result, indent=1) + "\n")
    elif not path.is_file():
        parser.error(f"no {path} to render")
    text = render(json.loads(path.read_text()))
    (args.out / "results.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
