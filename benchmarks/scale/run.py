"""Scaling out: thread policy under contention, and experiment grids on processes and Dask.

Three measurements, each in one run on this machine (2 cores), every number in
``results.json`` and the tables in ``results.md`` (``--out``, by default beside this file):

1. **Threads.** One training (``TaskIncrementalRegressor`` at its defaults but a fixed
   number of epochs, replay, on two bundled OpenCap tasks) timed alone and beside one other
   busy process — a pure-Python loop on one core, and a second identical training — for
   ``n_threads`` = "auto" (the default: 1), 2 and None (torch's own default, which is 2 here).
2. **Grid.** ``run_grid`` over 2 strategies x 4 seeds on the bundled OpenCap stream, serial,
   on 2 local processes (joblib's loky) and on a 2-worker ``distributed.LocalCluster``
   (1 thread per worker) started by this script.
3. **Paper-size estimate**, on paper, from the measured cost per cell: the full reproduction
   grid (datasets x models x seeds) at 2, 16 and 128 workers.

Run alone on an otherwise idle machine: ``python benchmarks/scale/run.py`` (about 10 min).
"""

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import joblib
import torch
from tqdm.auto import tqdm

from skprospective import ProspectiveRehearsalRegressor, TaskIncrementalRegressor
from skprospective._provenance import code_revision
from skprospective.cli._demo import opencap_task_stream
from skprospective.evaluation import run_grid

HERE = Path(__file__).resolve().parent
BUSY = "while True: pass"
TRAIN_EPOCHS = 15


def training_stream():
    stream, _ = opencap_task_stream()
    return {task: stream[task] for task in ("squat", "sit_to_stand")}


def one_training(n_threads, stream):
    """Wall time of learning the stream's tasks in sequence (fixed epochs, no early stop)."""
    est = TaskIncrementalRegressor(n_threads=n_threads, max_epochs=TRAIN_EPOCHS,
                                   patience=TRAIN_EPOCHS + 1, random_state=0)
    start = time.perf_counter()
    for task, (X, y, _, _, seq, _) in stream.items():
        est.partial_fit(X, y, task=task, sequence=seq)
    return time.perf_counter() - start


def _training_process(n_threads):
    code = (f"import sys; sys.path.insert(0, {str(HERE)!r}); "
            "from run import one_training, training_stream; "
            f"one_training({n_threads!r}, training_stream())")
    return subprocess.Popen([sys.executable, "-c", code])


def measure_threads(stream, bar, settings=("auto", 2, None)):
    rows = []
    for n_threads in settings:
        label = {"auto": "auto (1)", 2: "2",
                 None: f"None (torch default, {torch.get_num_threads()})"}[n_threads]
        idle = one_training(n_threads, stream)
        bar.update()
        busy = subprocess.Popen([sys.executable, "-c", BUSY])
        try:
            time.sleep(0.5)
            beside_loop = one_training(n_threads, stream)
        finally:
            busy.kill()
            busy.wait()
        bar.update()
        other = _training_process(n_threads)
        try:
            time.sleep(2.0)  # let it get past its imports into training
            beside_training = one_training(n_threads, stream)
        finally:
            other.kill()
            other.wait()
        bar.update()
        rows.append({"n_threads": label, "idle_s": idle, "beside_busy_loop_s": beside_loop,
                     "beside_training_s": beside_training,
                     "ratio_busy_loop": beside_loop / idle,
                     "ratio_training": beside_training / idle})
    return rows


def grid_estimators(max_epochs):
    common = dict(max_epochs=max_epochs, random_state=0)
    return {"replay": TaskIncrementalRegressor(strategy="replay", **common),
            "prospective": ProspectiveRehearsalRegressor(**common)}


def measure_grid(max_epochs, bar):
    stream, _ = opencap_task_stream()
    streams = {"opencap": stream}
    seeds = [0, 1, 2, 3]
    estimators = grid_estimators(max_epochs)
    timings, frames = {}, {}
    start = time.perf_counter()
    frames["serial"] = run_grid(estimators, streams, seeds=seeds, progress=False)
    timings["serial"] = time.perf_counter() - start
    bar.update()
    start = time.perf_counter()
    frames["processes"] = run_grid(estimators, streams, seeds=seeds, n_jobs=2, progress=False)
    timings["processes"] = time.perf_counter() - start
    bar.update()
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster):
        with joblib.parallel_backend("dask"):
            start = time.perf_counter()
            frames["dask"] = run_grid(estimators, streams, seeds=seeds, progress=False)
            timings["dask"] = time.perf_counter() - start
    bar.update()
    reference = frames["serial"].drop(columns="fit_seconds").reset_index(drop=True)
    identical = {k: bool(f.drop(columns="fit_seconds").reset_index(drop=True).equals(reference))
                 for k, f in frames.items()}
    cells = len(estimators) * len(seeds)
    per_cell = timings["serial"] / cells
    data_mb = sum(a.nbytes for part in stream.values() for a in part if a is not None) / 1e6
    return {"cells": cells, "seconds": timings, "identical_to_serial": identical,
            "speedup_processes": timings["serial"] / timings["processes"],
            "dask_vs_processes": timings["dask"] / timings["processes"],
            "seconds_per_cell": per_cell, "data_mb_per_cell": data_mb,
            "max_epochs": max_epochs}


#: The full reproduction grid (``skprospective reproduce --full``): (dataset, task streams,
#: relative cost of one cell against the bundled OpenCap stream, data per cell in MB).
PAPER_GRID = [
    ("OpenCap 7 activities (bundled)", 1, 1.0, None),
    ("EPIC 5 speeds", 1, 2.5, 2.4),
    ("CMU locomotion", 1, 0.4, 1.0),
    ("Hamner running, 7 subjects", 7, 0.35, 0.4),
]
PAPER_MODELS = 14  # strategies, heads, joint, noise controls (claims 1-4, 10)
PAPER_SEEDS = 10


def paper_estimate(seconds_per_cell_default, data_mb_opencap):
    cells = sum(streams for _, streams, _, _ in PAPER_GRID) * PAPER_MODELS * PAPER_SEEDS
    cost = sum(streams * rel for _, streams, rel, _ in PAPER_GRID) * PAPER_MODELS * PAPER_SEEDS
    total_s = cost * seconds_per_cell_default
    rows = []
    for workers in (2, 16, 128):
        # Cells are independent: wall time is the work divided over the workers, but never
        # less than the longest single cell (an EPIC run).
        longest = max(rel for _, _, rel, _ in PAPER_GRID) * seconds_per_cell_default
        rows.append({"workers": workers,
                     "wall_minutes": max(total_s / workers, longest) / 60})
    datasets = [{"dataset": name, "streams": streams, "relative_cost": rel,
                 "data_mb_per_cell": data_mb_opencap if mb is None else mb}
                for name, streams, rel, mb in PAPER_GRID]
    return {"cells": cells, "cpu_hours": total_s / 3600, "by_workers": rows,
            "datasets": datasets, "models": PAPER_MODELS, "seeds": PAPER_SEEDS,
            "seconds_per_cell_opencap_default": seconds_per_cell_default}


def render(results):
    lines = ["# Scaling out: results", "",
             f"Code {results['revision']}, {results['date']}, {results['machine']}. "
             "Every ratio is from one run of `python benchmarks/scale/run.py` on an otherwise "
             "idle machine.", "",
             "## Training beside another busy process (2 cores)", "",
             f"One training: replay, 2 bundled OpenCap tasks (squat, sit-to-stand), "
             f"{results.get('train_epochs', TRAIN_EPOCHS)} epochs per task without early "
             "stopping, defaults otherwise.", "",
             "| n_threads | idle (s) | beside a busy loop (s) | ratio | beside a 2nd training (s) "
             "| ratio |", "|---|---|---|---|---|---|"]
    for row in results["threads"]:
        lines.append(f"| {row['n_threads']} | {row['idle_s']:.1f} | "
                     f"{row['beside_busy_loop_s']:.1f} | {row['ratio_busy_loop']:.2f}x | "
                     f"{row['beside_training_s']:.1f} | {row['ratio_training']:.2f}x |")
    g = results["grid"]
    lines += ["", "## A 2 strategies x 4 seeds grid on the bundled data", "",
              f"`run_grid` over replay and prospective x seeds 0-3 on the OpenCap stream "
              f"(7 tasks, {g['max_epochs']} epochs per task); {g['cells']} cells, "
              f"{g['data_mb_per_cell']:.1f} MB of data per cell.", "",
              "| where | wall (s) | vs serial | results identical to serial |",
              "|---|---|---|---|"]
    for key, label in (("serial", "serial"), ("processes", "2 local processes (loky)"),
                       ("dask", "2-worker Dask LocalCluster")):
        s = g["seconds"][key]
        lines.append(f"| {label} | {s:.1f} | {g['seconds']['serial'] / s:.2f}x | "
                     f"{g['identical_to_serial'][key]} |")
    lines += ["", f"Dask / local processes: {g['dask_vs_processes']:.2f}x.", ""]
    p = results["paper_estimate"]
    lines += ["## The full reproduction grid, estimated", "",
              f"{p['cells']} cells ({p['models']} models x {p['seeds']} seeds x task streams), "
              f"{p['cpu_hours']:.1f} CPU-hours at the measured "
              f"{p['seconds_per_cell_opencap_default']:.0f} s per OpenCap cell at the default "
              "budget (one thread per cell), scaled by each dataset's relative cost.", "",
              "| dataset | task streams | cost per cell vs OpenCap | data per cell (MB) |",
              "|---|---|---|---|"]
    for d in p["datasets"]:
        lines.append(f"| {d['dataset']} | {d['streams']} | {d['relative_cost']:.2f} | "
                     f"{d['data_mb_per_cell']:.1f} |")
    lines += ["", "| workers | wall time (min) |", "|---|---|"]
    for row in p["by_workers"]:
        lines.append(f"| {row['workers']} | {row['wall_minutes']:.0f} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    global TRAIN_EPOCHS
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE, help="folder for the results")
    parser.add_argument("--grid-epochs", type=int, default=5,
                        help="epochs per task in the grid measurement (default 5)")
    parser.add_argument("--train-epochs", type=int, default=TRAIN_EPOCHS,
                        help=f"epochs per task of the thread measurement (default {TRAIN_EPOCHS})")
    parser.add_argument("--threads", default="auto,2,None",
                        help="n_threads settings to time, comma-separated (default auto,2,None; "
                             "None is torch's own default, the core count)")
    parser.add_argument("--report-only", action="store_true",
                        help="rewrite results.md from results.json")
    args = parser.parse_args(argv)
    TRAIN_EPOCHS = args.train_epochs
    settings = [None if t == "None" else t if t == "auto" else int(t)
                for t in args.threads.split(",")]
    args.out.mkdir(parents=True, exist_ok=True)
    if args.report_only:
        results = json.loads((args.out / "results.json").read_text())
    else:
        stream = training_stream()
        with tqdm(total=3 * len(settings) + 4, desc="scale benchmark", unit="step") as bar:
            threads = measure_threads(stream, bar, settings)
            grid = measure_grid(args.grid_epochs, bar)
            start = time.perf_counter()
            default_cell = run_grid(grid_estimators(30), {"opencap": opencap_task_stream()[0]},
                                    seeds=[0], progress=False)
            per_cell_default = (time.perf_counter() - start) / 2
            bar.update()
        results = {
            "revision": code_revision(), "date": time.strftime("%Y-%m-%d"),
            "machine": f"{os.cpu_count()} cores, {platform.processor() or platform.machine()}",
            "threads": threads, "train_epochs": TRAIN_EPOCHS, "grid": grid,
            "paper_estimate": paper_estimate(per_cell_default, grid["data_mb_per_cell"]),
            "default_cells_ok": bool((default_cell["status"] == "ok").all()),
        }
        (args.out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    text = render(results)
    (args.out / "results.md").write_text(text)
    print(text)
    return 0 if math.isfinite(results["grid"]["speedup_processes"]) else 1


if __name__ == "__main__":
    sys.exit(main())
