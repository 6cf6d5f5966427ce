"""What task-free streaming costs per step: the recogniser and the mode switcher.

Models: ``TaskIncrementalRegressor`` (TCN, window 32) on the bundled OpenCap activities,
the seven tasks of ``skprospective demo`` in order, one epoch per task (latency depends on
the architecture, not on the fit), once per recogniser kind (``summary``, the default;
``summary/16``, the summary averaged over sub-windows of 16 samples,
``recognizer_window=16``; and ``features``). One ONNX artifact without recogniser (``export_model(recognizer=False)``)
and one with each kind's; one thread.

Variants, interleaved in rounds (the order reversed every other round) so that load from
other processes hits them alike: ``StreamingPredictor.step`` with a fixed task on the
artifact without recogniser (the baseline), the same on an artifact with a recogniser
(the graph also computes the probabilities), and ``task="auto"`` on it (probabilities
plus the ``ModeSwitcher`` decision and the switch smoothing) with the recogniser every
30 ms (the default, ``ModeSwitcher(period=0.03)``: the heads alone run on the steps in
between) and on every sample (``period=None``; for the default recogniser also every 20
and 50 ms); the same fixed-task and ``task="auto"`` steps on ``.pt2`` artifacts (the
torch.export runtime, default recogniser); the eager estimator with a fixed task and
with ``task="auto"``. Target (task-free issue): the recogniser adds at most 20 % to the
median step.

Run: ``python benchmarks/task_free_latency/run.py`` (about 3 minutes; run it alone on the
machine). Writes ``results.json`` and ``results.md`` beside this script.
"""

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

HERE = Path(__file__).resolve().parent
TASKS = ["walking", "walking_toe_in", "walking_toe_out", "walking_trunk_sway",
         "sit_to_stand", "squat", "drop_jump"]


#: Recognisers measured, the default first; "summary/16": recognizer_window=16.
KINDS = ("summary", "summary/16", "features")
#: ModeSwitcher(period=) by default: seconds between two recognitions; None: every sample.
PERIOD = 0.03
#: The other recognition periods measured with the default recogniser (ONNX).
OTHER_PERIODS = (0.02, 0.05)


def _period_label(period):
    return "every sample" if period is None else f"every {period * 1e3:.0f} ms"


def fitted_model(kind):
    from skprospective import TaskIncrementalRegressor
    from skprospective.datasets import load_opencap_activities, residual_limb

    bunch = residual_limb(load_opencap_activities(target="knee_angle_r"),
                          target="knee_angle_r", level="transfemoral")
    X, y = bunch.data.to_numpy(), np.asarray(bunch.target, dtype=float).ravel()
    task, sequence = np.asarray(bunch.task), np.asarray(bunch.sequence)
    recognizer, _, length = kind.partition("/")
    est = TaskIncrementalRegressor(window=32, max_epochs=1, recognizer_epochs=5,
                                   recognizer=recognizer,
                                   recognizer_window=int(length) if length else None,
                                   random_state=0)
    for label in tqdm(TASKS, desc=f"fitting ({kind} recogniser)", unit="task"):
        rows = task == label
        est.partial_fit(X[rows], y[rows], task=label, sequence=sequence[rows])
    return est, X, bunch.sampling_rate


def predictors(models, rate, folder):
    """The streaming variants: one artifact without recogniser (the baseline) and, per
    recogniser kind, the artifact with it and the eager estimator, ``task="auto"`` with
    the recogniser every :data:`PERIOD` (the default) and on every sample. The regression
    is the same for every kind (the recogniser trains from its own random stream)."""
    from skprospective.deploy import StreamingPredictor, export_model

    first = models[KINDS[0]]
    without = Path(folder) / "without.onnx"
    export_model(first, without, sampling_rate=rate, recognizer=False)
    sizes = {"without recogniser": without.stat().st_size}

    def switching(period):
        return {"sample_rate": rate, "max_rate": 600.0, "period": period}

    variants = {
        "ONNX, fixed task, no recogniser in the graph": StreamingPredictor.from_artifact(
            without, task="walking"),
        "eager, fixed task": StreamingPredictor(first, task="walking"),
    }
    # The torch.export runtime (a .pt2 artifact), default recogniser only: its one graph
    # computes the probabilities on every step, so the period saves nothing there.
    for name, recognizer in (("without", False), ("summary", "auto")):
        path = Path(folder) / f"{name}.pt2"
        export_model(first, path, format="pt2", sampling_rate=rate, recognizer=recognizer)
        if recognizer is False:
            variants["pt2, fixed task, no recogniser in the graph"] = (
                StreamingPredictor.from_artifact(path, task="walking"))
        else:
            variants[f"pt2, task='auto', summary recogniser {_period_label(PERIOD)}"] = (
                StreamingPredictor.from_artifact(path, task="auto",
                                                 switcher=switching(PERIOD)))
    for kind, est in models.items():
        path = Path(folder) / f"{kind.replace('/', '-')}.onnx"
        export_model(est, path, sampling_rate=rate)
        sizes[f"with {kind} recogniser"] = path.stat().st_size
        variants[f"ONNX, fixed task, {kind} recogniser in the graph"] = (
            StreamingPredictor.from_artifact(path, task="walking"))
        periods = (PERIOD, None) + (OTHER_PERIODS if kind == KINDS[0] else ())
        for period in periods:
            variants[f"ONNX, task='auto', {kind} recogniser {_period_label(period)}"] = (
                StreamingPredictor.from_artifact(path, task="auto",
                                                 switcher=switching(period)))
        for period in (PERIOD, None):
            variants[f"eager, task='auto', {kind} recogniser {_period_label(period)}"] = (
                StreamingPredictor(est, task="auto", switcher=switching(period)))
    return variants, sizes


def bench(variants, X, rounds, per_round, warmup=200):
    times = {name: [] for name in variants}
    medians = {name: [] for name in variants}
    for p in variants.values():
        for x in X[:warmup]:
            p.step(x)
    clock = time.perf_counter
    for r in tqdm(range(rounds), desc="latency rounds", unit="round"):
        order = list(variants.items())
        if r % 2:
            order.reverse()
        rows = X[r * per_round % len(X):][:per_round]
        for name, p in order:
            steps = []
            for x in rows:
                t = clock()
                p.step(x)
                steps.append(clock() - t)
            times[name] += steps
            # Paired by round: every variant ran the same rows within about a second, so a
            # ratio of two round medians is immune to the machine's slower and faster phases.
            medians[name].append(np.median(steps))
    medians = {name: np.asarray(m) for name, m in medians.items()}
    return {name: {"median_us": float(np.median(t) * 1e6), "mean_us": float(np.mean(t) * 1e6),
                   "p99_us": float(np.percentile(t, 99) * 1e6), "n": len(t),
                   "round_medians_us": (medians[name] * 1e6).round(2).tolist()}
            for name, t in times.items()}


def paired_ratio(latency, name, base):
    """Median over rounds of (this variant's round median / the baseline's), and its
    25th and 75th percentiles."""
    ratio = (np.asarray(latency[name]["round_medians_us"])
             / np.asarray(latency[base]["round_medians_us"]))
    return np.percentile(ratio, [50, 25, 75])


def markdown(results):
    lat, meta = results["latency"], results["meta"]
    lines = ["# Task-free streaming: step latency", "",
             f"Generated by `python benchmarks/task_free_latency/run.py` (code {meta['revision']},"
             f" {meta['date']}, {meta['machine']}, load average {meta['load_start']:.1f} at "
             f"the start, {meta['load_end']:.1f} at the end). One thread, batch 1, default "
             "TCN (window 32) with seven OpenCap task heads; each recogniser kind of the "
             "estimators in turn. ONNX artifact "
             + ", ".join(f"{size / 1e3:.0f} kB {name}" for name, size in meta["sizes"].items())
             + ".", "",
             "| step | median (µs) | mean (µs) | p99 (µs) | median vs the same runtime's "
             "fixed task | paired by round (IQR) | mean vs fixed task |",
             "|---|---|---|---|---|---|---|"]
    bases = {"ONNX": "ONNX, fixed task, no recogniser in the graph",
             "pt2": "pt2, fixed task, no recogniser in the graph",
             "eager": "eager, fixed task"}
    for name, row in lat.items():
        base_name = bases[name.split(",")[0]]
        if base_name not in lat:  # runs from before the pt2 rows
            continue
        base = lat[base_name]["median_us"]
        base_mean = lat[base_name].get("mean_us")
        mean = row.get("mean_us")
        paired = "–"
        if "round_medians_us" in row:
            mid, low, high = paired_ratio(lat, name, base_name)
            paired = f"{mid:.2f}× ({low:.2f}–{high:.2f})"
        lines.append(f"| {name} | {row['median_us']:.0f} | "
                     + ("–" if mean is None else f"{mean:.0f}") + f" | {row['p99_us']:.0f} | "
                     f"{row['median_us'] / base:.2f}× | {paired} | "
                     + ("–" if mean is None else f"{mean / base_mean:.2f}×") + " |")
    lines += ["", "Paired by round: the median over rounds of a variant's median step in the "
              "round divided by the baseline's in the same round (every variant runs the "
              "same 50 samples within about a second of the others; this ratio is the one "
              "that repeats from run to run on this shared machine).",
              "", "Target: task-free streaming adds at most 20 % to the median step "
              "(ratio ≤ 1.20 for `task='auto'`). By default (`ModeSwitcher(period="
              f"{PERIOD})`) the recogniser runs on one step in "
              + (f"{round(PERIOD * meta['rate'])} (OpenCap: {meta['rate']:g} Hz)"
                 if "rate" in meta else f"every {PERIOD:g} s")
              + " and the heads alone on the others (for ONNX a second session of the same "
              "file, pruned to the angles), so the median step is a heads-only step; the "
              "mean and the p99 say what the recognition steps cost. `every sample`: the "
              "recogniser on every step (`period=None`)."]
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=200)
    parser.add_argument("--per-round", type=int, default=50)
    parser.add_argument("--out", type=Path, default=HERE)
    args = parser.parse_args(argv)
    import torch

    from skprospective._provenance import code_revision

    torch.set_num_threads(1)
    load_start = os.getloadavg()[0]
    models = {}
    for kind in KINDS:
        models[kind], X, rate = fitted_model(kind)
    with tempfile.TemporaryDirectory() as folder:
        variants, sizes = predictors(models, rate, folder)
        latency = bench(variants, X, args.rounds, args.per_round)
    results = {"meta": {"revision": code_revision(), "date": time.strftime("%Y-%m-%d %H:%M"),
                        "machine": f"{os.cpu_count()} cores, {platform.machine()}",
                        "load_start": load_start, "load_end": os.getloadavg()[0],
                        "sizes": sizes, "recognizers": list(KINDS), "rate": float(rate)},
               "latency": latency}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(results, indent=1) + "\n")
    text = markdown(results)
    (args.out / "results.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
