"""Robustness and analysis benchmark on real treadmill gait data (EPIC OA08).

Trains ProspectiveRehearsalRegressor and TaskIncrementalRegressor(strategy=Replay())
task-incrementally on five treadmill speeds (slow to fast), then runs the analyses of
Dey et al. (TMLR 2025, Experiments section and appendix) on the held-out last 30 % of
every speed: Gaussian-noise and FGSM sweeps, linear/MLP probes of the backbone
features, Lyapunov exponents of the predicted hip trajectories against the ground
truth, train/test JS distance against ΔR², and Wilcoxon signed-rank tests with
Bonferroni correction. Writes ``results.md`` and ``results.json`` beside this file.

Setup (the core issue's floor): hip angle from the 12 IMU channels, speeds
0.4/0.6/0.8/1.0/1.2 m/s, every 2nd sample (≈50 Hz), first 70 % of each file for
training. The data has no licence; it is read from ``../shared/datasets`` and never
copied into the repository.

Usage::

    python benchmarks/robustness/run.py [--data PATH] [--seed 0] [--figure out.png]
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

from skprospective import ProspectiveRehearsalRegressor, TaskIncrementalRegressor
from skprospective._provenance import code_revision
from skprospective.evaluation import (
    compare_many,
    fgsm_sweep,
    js_distance,
    noise_sweep,
    probe,
    shift_trend,
    stability_table,
)
from skprospective.metrics import r2
from skprospective.strategies import Replay

HERE = Path(__file__).resolve().parent
DEFAULT_DATA = Path(os.environ.get(
    "SKPROSPECTIVE_SHARED_DATASETS", HERE.parents[2] / "shared" / "datasets"
)) / "epic-oa08-treadmill-speeds"
SPEEDS = ("04", "06", "08", "10", "12")
LEVELS = (0.0, 0.1, 0.25, 0.5, 1.0)
TAUS = (0.0, 0.05, 0.1, 0.25, 0.5)
STEP = 2  # every 2nd sample: 100 Hz -> 50 Hz
TRAIN_FRACTION = 0.7
N_REPEATS = 5


def load(data_dir):
    """Per speed: (X_train, y_train, X_test, y_test) from the raw CSV files."""
    tasks = {}
    for code in SPEEDS:
        frame = pd.read_csv(data_dir / f"OA08_{code}.csv").iloc[::STEP]
        X = frame.iloc[:, 1:13].to_numpy(dtype=np.float64)  # the 12 IMU channels
        y = frame["Hip Angle"].to_numpy(dtype=np.float64)
        n_train = int(TRAIN_FRACTION * len(frame))
        tasks[f"speed_{int(code) / 10:.1f}"] = (X[:n_train], y[:n_train], X[n_train:], y[n_train:])
    return tasks


def train(models, tasks):
    seconds = {}
    for name, model in models.items():
        start = time.perf_counter()
        for label, (X, y, _, _) in tasks.items():
            model.partial_fit(X, y, task=label)
        seconds[name] = time.perf_counter() - start
        print(f"trained {name} in {seconds[name]:.0f} s", flush=True)
    return seconds


def per_task(sweep, models, tasks, values, **kwargs):
    """Run a sweep on each task's test set; noise/attack scale is per task."""
    frames = []
    for label, (_, _, X, y) in tasks.items():
        frame = sweep(models, X, y, values, task=label, **kwargs)
        frames.append(frame.assign(task=label))
    return pd.concat(frames, ignore_index=True)


def md_table(frame, floatfmt=".3f", formats=None):
    """A markdown table; ``formats`` maps column names to their own format spec."""
    formats = formats or {}
    cols = [str(c) for c in frame.columns]
    lines = ["| " + " | ".join([frame.index.name or ""] + cols) + " |",
             "|" + "---|" * (len(cols) + 1)]
    for idx, row in frame.iterrows():
        cells = [
            format(v, formats.get(col, floatfmt)) if isinstance(v, (float, np.floating)) else str(v)
            for col, v in zip(cols, row, strict=True)
        ]
        lines.append("| " + " | ".join([str(idx)] + cells) + " |")
    return "\n".join(lines)


def revision():
    """Short git commit of the code that produced the numbers (+ "-dirty" if edited)."""
    return code_revision(HERE)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--figure", type=Path, default=None, help="also save the sweep plot")
    parser.add_argument("--out", type=Path, default=HERE)
    args = parser.parse_args(argv)
    if not args.data.is_dir():
        raise SystemExit(f"data folder not found: {args.data} (set SKPROSPECTIVE_SHARED_DATASETS)")
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    tasks = load(args.data)
    models = {
        "prospective": ProspectiveRehearsalRegressor(random_state=args.seed),
        "replay": TaskIncrementalRegressor(strategy=Replay(), random_state=args.seed),
    }
    train_seconds = train(models, tasks)

    # Clean per-task R² after the last task.
    clean = pd.DataFrame({
        name: {label: r2(y, m.predict(X, task=label)) for label, (_, _, X, y) in tasks.items()}
        for name, m in models.items()
    })
    clean.index.name = "task"

    noise = per_task(noise_sweep, models, tasks, LEVELS, n_repeats=N_REPEATS, random_state=args.seed)
    fgsm = per_task(fgsm_sweep, models, tasks, TAUS, n_repeats=N_REPEATS, random_state=args.seed)
    noise_table = noise.pivot_table(index="level", columns="estimator", values="r2", aggfunc="mean")
    fgsm_table = fgsm.pivot_table(index="tau", columns=["attack", "estimator"], values="r2",
                                  aggfunc="mean")
    fgsm_table.columns = [f"{a}/{e}" for a, e in fgsm_table.columns]
    print("noise and FGSM sweeps done", flush=True)

    # Probes of the frozen backbone features on all test data (task = label).
    X_all = np.vstack([t[2] for t in tasks.values()])
    labels = np.concatenate([[label] * len(t[2]) for label, t in tasks.items()])
    sequence = np.concatenate([[i] * len(t[2]) for i, t in enumerate(tasks.values())])
    probes = pd.DataFrame({
        (name, kind): probe(m, X_all, labels, kind=kind, cv=5, sequence=sequence,
                            random_state=args.seed)
        for name, m in models.items() for kind in ("linear", "mlp")
    }).T
    probes.index = [f"{n}/{k}" for n, k in probes.index]
    probes.index.name = "model/probe"

    # Lyapunov exponents of the predicted test trajectory of every task vs ground truth.
    lyap_rows = []
    for label, (_, _, X, y) in tasks.items():
        trajectories = {"ground truth": y, **{n: m.predict(X, task=label) for n, m in models.items()}}
        table = stability_table(trajectories, tau=STEP / 100.0)
        lyap_rows.append(table.assign(task=label))
    lyap = pd.concat(lyap_rows)
    lyap.index.name = "trajectory"
    lyap_median = lyap.groupby(level=0).median(numeric_only=True).loc[
        ["ground truth", "prospective", "replay"]
    ]

    # Distribution shift: JS distance of train vs test inputs per task, against ΔR².
    js = pd.Series({label: js_distance(Xtr, Xte) for label, (Xtr, _, Xte, _) in tasks.items()})
    delta = clean["prospective"] - clean["replay"]
    trend = shift_trend(js.to_numpy(), delta.to_numpy())

    # Wilcoxon signed-rank tests (paired), Bonferroni over the three comparisons.
    def paired(frame, key, extra=()):
        part = frame[(frame[key] > 0)]
        for col, val in extra:
            part = part[part[col] == val]
        means = part.groupby(["task", key, "estimator"]).r2.mean().unstack("estimator")
        return means["prospective"].to_numpy(), means["replay"].to_numpy()

    tests = compare_many({
        "clean R², 5 tasks": (clean["prospective"].to_numpy(), clean["replay"].to_numpy()),
        "noise R², 5 tasks x 4 levels": paired(noise, "level"),
        "FGSM R², 5 tasks x 4 taus": paired(fgsm, "tau", extra=[("attack", "fgsm")]),
    })

    elapsed = time.perf_counter() - t0
    if args.figure is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from skprospective.evaluation import plot_robustness

        fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
        plot_robustness(fgsm.groupby(["estimator", "attack", "tau", "repeat"], as_index=False)
                        .r2.mean(), attack=None, ax=axes[0])
        plot_robustness(noise.groupby(["estimator", "level", "repeat"], as_index=False).r2.mean(),
                        ax=axes[1])
        fig.tight_layout()
        fig.savefig(args.figure, dpi=120)

    env = (f"code {revision()}, torch {torch.__version__}, 1 thread, Python {platform.python_version()}, "
           f"{platform.processor() or platform.machine()}; seed {args.seed}; "
           f"total wall time {elapsed:.0f} s (training: "
           + ", ".join(f"{k} {v:.0f} s" for k, v in train_seconds.items()) + ")")
    lines = [
        "# Robustness and analysis benchmark: prospective rehearsal vs conventional replay",
        "",
        f"Generated by `python benchmarks/robustness/run.py` — {env}.",
        "",
        "Data: EPIC OA08 treadmill (real, one older adult, no licence: read from "
        "`../shared/datasets`, not shipped). Hip angle from the 12 IMU channels, speeds "
        "0.4/0.6/0.8/1.0/1.2 m/s learned one after another (slow to fast), every 2nd sample "
        "(≈50 Hz), first 70 % of each file for training, last 30 % for every number below. "
        "Both models use the estimators' defaults (TCN backbone, task heads, window 32, "
        "rehearsal 3000, Adam 1e-3, 30 epochs per task) and the same seed.",
        "",
        "## Clean R² per task after the last task",
        "", md_table(clean), "",
        f"## Gaussian noise (mean R² over 5 tasks × {N_REPEATS} noise draws)",
        "", "Noise std = L × per-feature std of each task's test inputs; both models see the "
        "same draws.", "", md_table(noise_table), "",
        "## FGSM (mean R² over 5 tasks)",
        "", "x' = x + τ·std·sign(∇ₓ SSE), white-box per model (its own `input_gradient`); "
        f"`random_sign` is the matched control with random signs of the same τ ({N_REPEATS} draws).",
        "", md_table(fgsm_table), "",
        "## Probes of the frozen backbone features (task classification, 5 tasks)",
        "", "5 contiguous time blocks per task as folds; chance balanced accuracy 0.2.", "",
        md_table(probes[["accuracy", "accuracy_std", "balanced_accuracy",
                         "balanced_accuracy_std"]].astype(float)), "",
        "## Lyapunov exponents (Eckmann, nolds.lyap_e; emb_dim 10, matrix_dim 4, 1/s)",
        "", "Median over the 5 tasks' test trajectories (≈870 samples each at 50 Hz); lower is "
        "more stable; only relative values are meaningful.", "",
        md_table(lyap_median), "",
        "Per task:", "", md_table(lyap.reset_index().set_index("task")), "",
        "## Distribution shift",
        "", "JS distance (30 bins, mean over the 12 features) between each task's train and "
        "test inputs, and ΔR² = prospective − replay (clean):", "",
        md_table(pd.DataFrame({"js_distance": js, "delta_r2": delta}).rename_axis("task"), ".4f"),
        "", f"Linear trend: slope {trend.slope:.3f}, r = {trend.rvalue:.2f}, "
        f"p = {trend.pvalue:.2f} (5 points).", "",
        "## Wilcoxon signed-rank tests (prospective vs replay, Bonferroni m = 3)",
        "", "Effect size: matched-pairs rank-biserial correlation (negative: prospective "
        "lower). The pairs of the noise and FGSM rows are (task, level) cells of one trained "
        "model pair, not independent subjects, so their p-values overstate the evidence; "
        "with 5 tasks the clean comparison cannot reach p < 0.0625.", "",
        md_table(tests[["n", "statistic", "pvalue", "pvalue_corrected", "effect_size",
                        "median_difference", "stars"]],
                 formats={"pvalue": ".2e", "pvalue_corrected": ".2e", "statistic": ".1f",
                          "median_difference": ".4f"}), "",
    ]
    (args.out / "results.md").write_text("\n".join(lines))
    (args.out / "results.json").write_text(json.dumps({
        "environment": env,
        "clean_r2": clean.to_dict(),
        "noise_r2": noise_table.to_dict(),
        "fgsm_r2": fgsm_table.to_dict(),
        "probes": probes.astype(float).to_dict(orient="index"),
        "lyapunov_median": lyap_median.to_dict(orient="index"),
        "js_distance": js.to_dict(),
        "delta_r2": delta.to_dict(),
        "shift_trend": {"slope": trend.slope, "rvalue": trend.rvalue, "pvalue": trend.pvalue},
        "wilcoxon": tests.to_dict(orient="index"),
    }, indent=2, default=float))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
