"""Does the validation loss rank the seeds? The question behind best-of-k restarts.

The spread over seeds of a task's R² comes from the initialisation
(``benchmarks/accuracy/results.md``: with it held, OpenCap's last task reads 0.906 ±
0.017 against 0.866 ± 0.067). Restarting from k initialisations and keeping the one
with the best validation score (scikit-learn's ``n_init``) narrows that only if the
validation score ranks the held-out outcomes. For each dataset and setting
(:data:`SETTINGS`) a ``TaskIncrementalRegressor`` (replay, no mode recogniser) learns
the tasks in order with each seed; per task it records the early-stopping score the
estimator restores (the lowest ``valid_loss`` in ``history_``, on the validation part
of that task's training data, when the task was learned) and, after the last task, the
R² on each task's held-out test part. Reported per dataset and setting: Spearman's rank
correlation over seeds between the last task's validation loss and its test R², and
between the sum of the validation losses and the mean test R²; and what keeping the
best of k = 3 seeds by those scores would give, over every triple of seeds: the mean
and sd of the chosen model's R², beside one seed's and the best of three by test R²
(the most any selection could give). Whole models are selected here; restarts inside
the estimator would select per task, so this bounds what a validation score can tell,
not what such an implementation would reach.

Run: ``python benchmarks/validation_ranking/run.py [--seeds 10] [--datasets opencap,cmu]
[--jobs 2] [--data-dir ../shared/datasets]`` (``--report-only`` rewrites
``results.md``). Cells run one torch thread each. Writes ``results.json`` and
``results.md`` beside this file.
"""

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from itertools import combinations
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from skprospective import TaskIncrementalRegressor
from skprospective._provenance import code_revision, environment
from skprospective.evaluation import BENCHMARKS, benchmark_streams
from skprospective.metrics import r2

HERE = Path(__file__).resolve().parent
DEFAULT_DATA = Path(os.environ.get("SKPROSPECTIVE_SHARED_DATASETS",
                                   HERE.parents[2] / "shared" / "datasets"))
#: Setting -> estimator parameters on top of replay without a recogniser.
SETTINGS = {"defaults": {}, "min_steps=0": {"min_steps": 0}}
K = 3


def cell(dataset, stream_name, stream, setting, seed):
    """Validation losses when each task was learned and test R² after the last one."""
    import torch

    torch.set_num_threads(1)
    estimator = TaskIncrementalRegressor(recognizer=None, random_state=seed,
                                         **SETTINGS[setting])
    start = time.perf_counter()
    validation = []
    for label, (X_tr, y_tr, _, _, s_tr, _) in stream.items():
        estimator.partial_fit(X_tr, y_tr, task=label, sequence=s_tr)
        validation.append(float(min(estimator.history_[-1][:, "valid_loss"])))
    seconds = time.perf_counter() - start
    test = [float(r2(y_te, estimator.predict(X_te, task=label, sequence=s_te)))
            for label, (_, _, X_te, y_te, _, s_te) in stream.items()]
    return {"dataset": dataset, "stream": stream_name, "setting": setting, "seed": seed,
            "tasks": list(stream), "valid_loss": validation, "r2": test,
            "train_seconds": seconds}


def selection(scores, outcomes, k=K):
    """Over every k-subset of seeds: the outcome of the seed with the lowest score
    (validation loss), of a random one, and of the best outcome; mean and sd over
    subsets of each."""
    chosen, best = [], []
    for subset in combinations(range(len(scores)), k):
        subset = list(subset)
        chosen.append(outcomes[subset[int(np.argmin(scores[subset]))]])
        best.append(outcomes[subset].max())
    return {"by_validation": (np.mean(chosen), np.std(chosen, ddof=1)),
            "one_seed": (np.mean(outcomes), np.std(outcomes, ddof=1)),
            "by_test": (np.mean(best), np.std(best, ddof=1))}


def summarise(records):
    """One row per (dataset, setting): rank correlations and best-of-k selections
    (Hamner-like multi-stream datasets: mean over streams per seed first)."""
    from scipy.stats import spearmanr

    frame = pd.DataFrame(records)
    rows = []
    for (dataset, setting), part in frame.groupby(["dataset", "setting"], sort=False):
        per_seed = part.assign(
            last_valid=part["valid_loss"].map(lambda v: v[-1]),
            sum_valid=part["valid_loss"].map(sum),
            last_r2=part["r2"].map(lambda v: v[-1]),
            mean_r2=part["r2"].map(np.mean)).groupby("seed")[
                ["last_valid", "sum_valid", "last_r2", "mean_r2", "train_seconds"]].mean()
        row = {"dataset": dataset, "setting": setting, "seeds": len(per_seed),
               "train_seconds": float(per_seed["train_seconds"].median())}
        for score, outcome in (("last_valid", "last_r2"), ("sum_valid", "mean_r2")):
            rho = spearmanr(per_seed[score], per_seed[outcome])
            row[f"rho_{outcome}"] = (float(rho.statistic), float(rho.pvalue))
            if len(per_seed) >= K:
                row[f"select_{outcome}"] = selection(per_seed[score].to_numpy(),
                                                     per_seed[outcome].to_numpy())
        rows.append(row)
    return rows


def render(results):
    meta = results["meta"]
    lines = ["# Does the validation loss rank the seeds?", "",
             f"Generated by `python benchmarks/validation_ranking/run.py` (see its "
             f"docstring) at code {meta['revision']}, {meta['date']}, {meta['seeds']} "
             f"seeds, {meta['seconds'] / 60:.0f} min with {meta['jobs']} cells at a time "
             "(one torch thread each). Replay, no mode recogniser; validation loss: the "
             "lowest `valid_loss` of the task's training (what early stopping restores), "
             "when the task was learned; R² on each task's held-out test part after the "
             "last task. ρ: Spearman's rank correlation over seeds (a useful score ranks "
             "low loss with high R², ρ near −1) with its p-value. Best of 3: over every "
             "triple of seeds, the R² of the one with the lowest validation loss (for the "
             "mean: the lowest sum over tasks), mean ± sd over triples, beside one seed's "
             "and the best of the three by test R² (the most a selection could give).", "",
             "| dataset | setting | seeds | outcome | ρ (p) | one seed | best of 3 by "
             "validation | best of 3 by test R² | train s |", "|---|---|---|---|---|---|---|---|---|"]
    for row in summarise(results["records"]):
        for outcome, label in (("last_r2", "last task's R²"), ("mean_r2", "mean R²")):
            rho, p = row[f"rho_{outcome}"]
            picks = row.get(f"select_{outcome}")
            cells = (["–"] * 3 if picks is None else
                     [f"{picks[k][0]:.3f} ± {picks[k][1]:.3f}"
                      for k in ("one_seed", "by_validation", "by_test")])
            lines.append(f"| {row['dataset']} | {row['setting']} | {row['seeds']} | {label} "
                         f"| {rho:+.2f} ({p:.2g}) | " + " | ".join(cells)
                         + f" | {row['train_seconds']:.0f} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--datasets", default="opencap,cmu",
                        help="comma-separated scenarios (default: opencap,cmu)")
    parser.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 (default 10)")
    parser.add_argument("--jobs", type=int, default=2, help="cells at once (default 2)")
    parser.add_argument("--data-dir", type=Path, default=DEFAULT_DATA,
                        help="folder holding the shared datasets")
    parser.add_argument("--report-only", action="store_true",
                        help="rewrite results.md from results.json")
    args = parser.parse_args(argv)
    path = HERE / "results.json"
    if args.report_only:
        if not path.exists():
            parser.error(f"no {path.name} beside the script")
        results = json.loads(path.read_text())
    else:
        datasets = args.datasets.split(",")
        unknown = [d for d in datasets if d not in BENCHMARKS]
        if unknown:
            parser.error(f"unknown dataset(s) {unknown}; choose from {sorted(BENCHMARKS)}")
        try:
            streams = {d: benchmark_streams(d, args.data_dir) for d in datasets}
        except FileNotFoundError as error:
            parser.error(str(error))
        start = time.perf_counter()
        cells = [(d, name, stream, setting, seed) for d, named in streams.items()
                 for name, stream in named.items() for setting in SETTINGS
                 for seed in range(args.seeds)]
        records = []
        with ProcessPoolExecutor(max(1, args.jobs)) as pool:
            futures = [pool.submit(cell, *c) for c in cells]
            for future in tqdm(as_completed(futures), total=len(futures),
                               desc="validation-ranking cells"):
                records.append(future.result())
        records.sort(key=lambda r: (r["dataset"], r["stream"], r["setting"], r["seed"]))
        results = {"meta": {"revision": code_revision(), "date": time.strftime("%Y-%m-%d %H:%M"),
                            "seeds": args.seeds, "jobs": args.jobs,
                            "seconds": time.perf_counter() - start,
                            "environment": environment()},
                   "records": records}
        path.write_text(json.dumps(results, indent=1) + "\n")
    text = render(results)
    (HERE / "results.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
