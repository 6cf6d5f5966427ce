"""The core issue's accuracy floor on real treadmill data, and forgetting per strategy.

EPIC OA08 (``../shared/datasets/epic-oa08-treadmill-speeds``; not redistributable, so it is
read from the shared folder): hip angle from the 12 IMU channels, speeds 0.4/0.6/0.8/1.0/1.2
m/s, every 2nd sample, the first 70 % of each recording for training and the last 30 % for
testing. The floor is a scikit-learn Ridge on 16 lagged samples trained separately per task;
the deep models learn the five speeds one after another.

Run: ``python benchmarks/epic_floor/run.py [--data path/to/epic-oa08-treadmill-speeds]``
Writes ``results.md`` (the tables) and ``results.json`` (every number) to ``--out``, by
default beside this file.
"""

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from sklearn.linear_model import Ridge
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from skprospective import ProspectiveRehearsalRegressor, TaskIncrementalRegressor
from skprospective._provenance import code_revision
from skprospective.datasets import load_epic_treadmill
from skprospective.evaluation import task_incremental
from skprospective.preprocessing import CausalWindows
from skprospective.strategies import FineTuning, Replay

HERE = Path(__file__).resolve().parent
DEFAULT = Path(os.environ.get(
    "SKPROSPECTIVE_SHARED_DATASETS", HERE.parents[2] / "shared" / "datasets"
)) / "epic-oa08-treadmill-speeds"
SPEEDS = ["speed_0.4", "speed_0.6", "speed_0.8", "speed_1.0", "speed_1.2"]


def task_stream(path):
    bunch = load_epic_treadmill(path)
    X, y = bunch.data.to_numpy(), np.asarray(bunch.target, dtype=float)
    stream = {}
    for speed in SPEEDS:
        rows = np.flatnonzero(bunch.task == speed)[::2]
        cut = int(0.7 * len(rows))
        stream[speed] = (X[rows[:cut]], y[rows[:cut]], X[rows[cut:]], y[rows[cut:]])
    return stream


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DEFAULT)
    parser.add_argument("--out", type=Path, default=HERE,
                        help="folder for results.json and results.md")
    args = parser.parse_args(argv)
    if not args.data.is_dir():
        raise SystemExit(f"data folder not found: {args.data} (set SKPROSPECTIVE_SHARED_DATASETS)")
    torch.set_num_threads(1)
    stream = task_stream(args.data)
    ridge = {
        t: make_pipeline(CausalWindows(16), StandardScaler(), Ridge()).fit(a, b).score(c, d)
        for t, (a, b, c, d) in stream.items()
    }
    rows = {"ridge per task (floor)": ridge}
    extra = {}
    configs = {
        "none": TaskIncrementalRegressor(strategy=FineTuning(), random_state=0),
        "replay": TaskIncrementalRegressor(strategy=Replay(), random_state=0),
        "prospective": ProspectiveRehearsalRegressor(random_state=0),
        "prospective, paper SGD (lr 1e-4, momentum 0.9)": ProspectiveRehearsalRegressor(
            optimizer="sgd", lr=1e-4, random_state=0),
    }
    for name, est in configs.items():
        start = time.perf_counter()
        result = task_incremental(est, stream)
        seconds = time.perf_counter() - start
        rows[name] = dict(zip(result.tasks, result.final["r2"]))
        fr = result.forgetting
        extra[name] = {"seconds": round(seconds, 1), "mean_FR": float(np.mean(fr)),
                       "worst_gap_to_floor": float(max(ridge[t] - rows[name][t] for t in SPEEDS)),
                       "first_task_after_own_stage": float(result.matrices["r2"][0, 0])}
        print(name, {k: round(v, 3) for k, v in rows[name].items()}, extra[name], flush=True)
    table = pd.DataFrame(rows).T
    table["mean"] = table.mean(axis=1)
    revision = code_revision(HERE)
    lines = [
        "# EPIC treadmill floor: R² on the last 30 % of each speed after the last task",
        "",
        f"Code revision {revision}; seed 0; one torch thread; defaults of the estimators "
        "(Adam lr 1e-3, 30 epochs per task, window 32, patience 10) unless named.",
        "",
        table.round(3).to_markdown(),
        "",
        "| model | wall time (s) | mean FR (RMSE) | worst gap to floor | first task R² right after it |",
        "| --- | --- | --- | --- | --- |",
    ]
    for name, e in extra.items():
        lines.append(f"| {name} | {e['seconds']} | {e['mean_FR']:.3f} | "
                     f"{e['worst_gap_to_floor']:.3f} | {e['first_task_after_own_stage']:.3f} |")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.md").write_text("\n".join(lines) + "\n")
    (args.out / "results.json").write_text(json.dumps({
        "r2": rows, "extra": extra,
        "machine": {"python": platform.python_version(), "torch": torch.__version__,
                    "revision": revision},
    }, indent=2))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
