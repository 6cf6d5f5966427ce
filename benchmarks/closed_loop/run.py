"""Closed-loop benchmark: do a model's own predictions, fed back through the device, hurt it?

Task-incremental learning on the bundled OpenCap activities (one subject, right ankle of a
transtibial prosthesis, 4 tasks in order: walking, sit-to-stand, squat, drop jump), with
device-side sensors from sagittal forward kinematics (``residual_limb(...,
device_sensors=True)``) in two scenarios:

- ``full``: the whole residual body (every recorded channel a below-knee amputee keeps,
  with velocities and accelerations) plus the prosthetic foot IMU (angle, angular velocity);
- ``onboard``: only what the prosthesis carries: socket IMU on the residual shank, the ankle
  encoder (last commanded angle) and the prosthetic foot IMU.

Strategies: ``none``, ``replay``, and prospective rehearsal with a learned dynamics model g
(the paper's) or the known kinematic coupling, each with horizon H = 1 (the paper's) and
H = 10, each beside its matched-noise control (``MatchedNoise``: the same windows, with
Gaussian noise of the same per-feature size as imagined minus original instead of the
imagined samples). The last trial of every task is held out. Evaluation on it: open-loop R² (recorded windows) and
closed-loop R² over 40-step rollouts (0.8 s) in which every prediction is fed through the
kinematic coupling into the next input, the step at which the error first exceeds half the
target's standard deviation, and paired Wilcoxon signed-rank tests over seeds with a
Bonferroni correction (closed-loop R², the primary metric, and closed-loop RMSE). Writes ``results.json``, ``results.md`` and ``closed_loop_error.png``
beside this file.

Commands are clamped to the ankle's range of motion (the recorded training range widened by
10 % on each side), as a device's safety limiter would; without it an unstable loop runs away
without bound and a single rollout dominates every mean.

Budget (to run in a few minutes on 2 cores): 50 Hz, window 16, TCN with 16 channels,
6 epochs per task (the default is 30), each g with the default 30 epochs, 10 seeds (the
fewest for which a two-sided Wilcoxon test over seeds can reach p < 0.05 after a Bonferroni
correction for 16 comparisons).

Usage::

    python benchmarks/closed_loop/run.py [--seeds 10] [--jobs 2] [--epochs 6] [--out DIR]
    python benchmarks/closed_loop/run.py --from-json results.json   # re-render only
"""

import argparse
import json
import multiprocessing
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from skprospective._provenance import code_revision

HERE = Path(__file__).resolve().parent
SCENARIOS = ("full", "onboard")
RATE = 50
WINDOW = 16
HORIZON = 40
N_SEGMENTS = 20
LONG_H = 10
BACKBONE = {"channels": 16}
EPOCHS = 6
# name -> (strategy name in skprospective.strategies.STRATEGIES, its parameters);
# "kinematic" is replaced by the scenario's coupling.
CONFIGS = {
    "none": ("none", {}),
    "replay": ("replay", {}),
    "prospective g H1": ("prospective", {}),
    "matched noise g H1": ("matched_noise", {}),
    f"prospective g H{LONG_H}": ("prospective", {"horizon": LONG_H}),
    f"matched noise g H{LONG_H}": ("matched_noise", {"horizon": LONG_H}),
    "prospective kin H1": ("prospective", {"coupling": "kinematic"}),
    "matched noise kin H1": ("matched_noise", {"coupling": "kinematic"}),
    f"prospective kin H{LONG_H}": ("prospective", {"coupling": "kinematic", "horizon": LONG_H}),
    f"matched noise kin H{LONG_H}": ("matched_noise", {"coupling": "kinematic",
                                                       "horizon": LONG_H}),
}
PROSPECTIVE = [name for name in CONFIGS if name.startswith("prospective")]


def control_of(name):
    return name.replace("prospective", "matched noise")


def load(scenario):
    """Device-sensor data of one scenario, and the held-out mask (last trial of each task)."""
    from skprospective.datasets import load_opencap_activities, residual_limb

    bunch = residual_limb(load_opencap_activities(tasks="coarse"), target="ankle_angle_r",
                          level="transtibial", sensors=scenario, device_sensors=True,
                          resample_to=RATE)
    test = np.zeros(len(bunch.data), dtype=bool)
    held_out = {}
    for task in bunch.task_names:
        trials = list(dict.fromkeys(bunch.sequence[bunch.task == task]))
        held_out[task] = trials[-1]
        test |= bunch.sequence == trials[-1]
    return bunch, test, held_out


def command_limits(y_train):
    """The prosthetic ankle's range of motion: the recorded training range, widened by 10 %."""
    low, high = float(np.min(y_train)), float(np.max(y_train))
    margin = 0.1 * (high - low)
    return low - margin, high + margin


def run_job(job):
    """Train every configuration for one (scenario, seed) and evaluate it."""
    scenario, seed, epochs = job
    import torch

    from skprospective import TaskIncrementalRegressor
    from skprospective.simulation import KinematicCoupling, closed_loop
    from skprospective.strategies import STRATEGIES

    torch.set_num_threads(1)
    bunch, test, _ = load(scenario)
    X, y = bunch.data.to_numpy(), bunch.target.to_numpy()
    task, sequence = bunch.task, bunch.sequence
    coupling = KinematicCoupling(bunch)
    limits = command_limits(y[~test])
    out = {}
    for name, (strategy, params) in CONFIGS.items():
        params = {k: (coupling if v == "kinematic" else v) for k, v in params.items()}
        est = TaskIncrementalRegressor(
            strategy=STRATEGIES[strategy](**params), window=WINDOW, max_epochs=epochs,
            backbone_params=BACKBONE, random_state=seed,
        )
        start = time.perf_counter()
        for label in bunch.task_names:
            rows = (task == label) & ~test
            est.partial_fit(X[rows], y[rows], task=label, sequence=sequence[rows])
        seconds = time.perf_counter() - start
        per_task = {}
        for i, label in enumerate(bunch.task_names):
            rows = test & (task == label)
            result = closed_loop(est, X[rows], y[rows], coupling, task=label,
                                 sequence=sequence[rows], horizon=HORIZON,
                                 n_segments=N_SEGMENTS, random_state=1000 * seed + i,
                                 command_limits=limits)
            per_task[label] = {**result.summary(),
                               "error_by_step": result.error_by_step.tolist(),
                               "open_loop_error_by_step": result.open_loop_error_by_step.tolist()}
        sensitivity = {
            label: {k: v for k, v in s.to_dict().items()
                    if k in ("share", "max_share", "most_responsive", "gain", "ignores_angle")}
            for label, s in getattr(est.strategy_, "dynamics_sensitivity_", {}).items()
        }
        out[name] = {"tasks": per_task, "train_seconds": seconds, "sensitivity": sensitivity}
    return scenario, seed, out


def summarise(runs, seeds):
    """Per scenario and configuration: per-seed means over tasks."""
    table = {}
    for scenario in SCENARIOS:
        table[scenario] = {}
        for name in CONFIGS:
            per_seed = [runs[scenario][seed][name]["tasks"] for seed in seeds]

            def metric(key, per_seed=per_seed):
                return [float(np.mean([t[key] for t in s.values()])) for s in per_seed]

            table[scenario][name] = {
                "open_loop_r2": metric("open_loop_r2"),
                "closed_loop_r2": metric("r2"),
                "closed_loop_rmse": metric("rmse"),
                "open_loop_rmse": metric("open_loop_rmse"),
                "divergence_steps": metric("divergence_steps"),
                "error_by_step": np.mean([[t["error_by_step"] for t in s.values()]
                                          for s in per_seed], axis=(0, 1)).tolist(),
                "open_loop_error_by_step": np.mean(
                    [[t["open_loop_error_by_step"] for t in s.values()] for s in per_seed],
                    axis=(0, 1)).tolist(),
            }
    return table


def comparisons(table, metric):
    """Wilcoxon signed-rank over seeds, two-sided, Bonferroni over the family's 16 comparisons.

    Each prospective variant against replay and against its own matched-noise control, in
    both scenarios, on one metric (``closed_loop_r2`` or ``closed_loop_rmse``).
    """
    from skprospective.evaluation import compare_many

    pairs = {}
    for scenario in SCENARIOS:
        rows = table[scenario]
        for name in PROSPECTIVE:
            for other in ("replay", control_of(name)):
                pairs[f"{scenario}: {name} vs {other}"] = (rows[name][metric], rows[other][metric])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy notes ties / exact p-values
        frame = compare_many(pairs)
    frame["mean_difference"] = [float(np.mean(np.subtract(*pairs[k]))) for k in frame.index]
    sign = -1 if metric.endswith("rmse") else 1  # lower RMSE is better
    frame["wins"] = [int(np.sum(sign * np.subtract(*pairs[k]) > 0)) for k in frame.index]
    return frame


def plot(table, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=False)
    colours = {"none": "0.6", "replay": "k"}
    palette = iter(plt.cm.tab10.colors)
    for name in PROSPECTIVE:
        colours[name] = colours[control_of(name)] = next(palette)
    steps = np.arange(HORIZON)
    for ax, scenario in zip(axes, SCENARIOS):
        for name, row in table[scenario].items():
            ax.plot(steps, row["error_by_step"], color=colours[name],
                    linestyle="--" if name.startswith("matched") else "-", label=name)
        ax.plot(steps, table[scenario]["replay"]["open_loop_error_by_step"], color="k",
                linestyle=":", label="replay, open loop")
        ax.set_title(f"{scenario} sensors")
        ax.set_xlabel(f"rollout step ({RATE} Hz)")
        ax.set_ylabel("closed-loop RMSE (deg), mean over tasks and seeds")
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def markdown(table, tests, meta):
    fmt = lambda v: f"{np.mean(v):.3f} ± {np.std(v, ddof=1):.3f}"  # noqa: E731
    n = meta["n_seeds"]
    lines = [
        "# Closed-loop benchmark: results",
        "",
        f"Generated by `python benchmarks/closed_loop/run.py` (code {meta['revision']}, "
        f"{n} seeds, {meta['epochs']} epochs, {meta['seconds']:.0f} s on "
        f"{meta['jobs']} processes). Mean ± sd over seeds of the per-task means over the 4 "
        f"held-out trials. Closed loop: {HORIZON}-step rollouts ({HORIZON / RATE:.1f} s) through "
        "the kinematic coupling, commands clamped to the ankle's range of motion; divergence: "
        f"first step with |error| > 0.5 sd of the trial's target ({HORIZON} = never). "
        "Interpretation: `README.md`.",
        "",
    ]
    for scenario in SCENARIOS:
        lines += [f"## {scenario} sensors", "",
                  "| strategy | open-loop R² | closed-loop R² | closed-loop RMSE (deg) | "
                  "divergence steps |", "|---|---|---|---|---|"]
        for name, row in table[scenario].items():
            lines.append(f"| {name} | {fmt(row['open_loop_r2'])} | {fmt(row['closed_loop_r2'])} | "
                         f"{fmt(row['closed_loop_rmse'])} | {fmt(row['divergence_steps'])} |")
        lines.append("")
    for metric, label, better in (("closed_loop_r2", "closed-loop R²", "positive"),
                                  ("closed_loop_rmse", "closed-loop RMSE (deg)", "negative")):
        frame = tests[metric]
        lines += [
            f"## Wilcoxon signed-rank tests on {label}, paired by seed",
            "",
            f"Two-sided, Bonferroni-corrected over the {len(frame)} comparisons of this table. "
            f"Difference = first minus second ({better}: the prospective variant is better); "
            f"wins = seeds (of {n}) in which the prospective variant is better.",
            "",
            "| comparison | mean diff | median diff | wins | p | p corrected | effect | |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for name, row in frame.iterrows():
            lines.append(
                f"| {name} | {row['mean_difference']:+.3f} | {row['median_difference']:+.3f} | "
                f"{row['wins']} | {row['pvalue']:.4f} | {row['pvalue_corrected']:.4f} | "
                f"{row['effect_size']:+.2f} | {row['stars']} |")
        lines.append("")
    lines += ["## Closed-loop R² per held-out task (mean over seeds)", ""]
    for scenario in SCENARIOS:
        per_task = meta["per_task"][scenario]
        tasks = list(next(iter(per_task.values())))
        lines += [f"### {scenario} sensors", "", "| strategy | " + " | ".join(tasks) + " |",
                  "|---|" + "---|" * len(tasks)]
        for name, values in per_task.items():
            lines.append(f"| {name} | " + " | ".join(f"{values[t]:.3f}" for t in tasks) + " |")
        lines.append("")
    lines += ["## Learned g: how strongly it responds to the angle input", "",
              "Largest per-feature share of the scrambled-angle one-step error that the true "
              "angle removes (0 = ignores the angle), median over seeds, per task.", ""]
    for scenario in SCENARIOS:
        shares = meta["sensitivity"][scenario]
        lines.append(f"- {scenario}: " + ", ".join(f"{k} {v:.2f}" for k, v in shares.items()))
    lines += ["", "![closed-loop error by step](closed_loop_error.png)", ""]
    return "\n".join(lines)


def revision():
    """Short git commit of the code that produced the numbers (+ "-dirty" if edited)."""
    return code_revision(HERE)


def _rounded(value, digits=5):
    """Floats to ``digits`` significant digits, recursively (keeps results.json small)."""
    if isinstance(value, dict):
        return {k: _rounded(v, digits) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_rounded(v, digits) for v in value]
    if isinstance(value, float):
        return float(f"{value:.{digits}g}")
    return value


def report(runs, meta, out):
    """Tables, tests, plot and files from the per-(scenario, seed) runs."""
    seeds = sorted(next(iter(runs.values())))
    table = summarise(runs, seeds)
    tests = {metric: comparisons(table, metric)
             for metric in ("closed_loop_r2", "closed_loop_rmse")}
    tasks = list(meta["setup"]["held_out_trials"])
    meta["sensitivity"] = {
        scenario: {
            label: float(np.median([runs[scenario][s]["prospective g H1"]["sensitivity"][label]
                                    ["max_share"] for s in seeds]))
            for label in tasks
        }
        for scenario in SCENARIOS
    }
    meta["per_task"] = {
        scenario: {
            name: {label: float(np.mean([runs[scenario][s][name]["tasks"][label]["r2"]
                                         for s in seeds])) for label in tasks}
            for name in CONFIGS
        }
        for scenario in SCENARIOS
    }
    plot(table, out / "closed_loop_error.png")
    (out / "results.json").write_text(json.dumps(_rounded({
        "meta": meta, "summary": table,
        "comparisons": {k: v.to_dict(orient="index") for k, v in tests.items()},
        "runs": {sc: {str(s): r for s, r in v.items()} for sc, v in runs.items()},
    }), separators=(",", ":")))
    text = markdown(table, tests, meta)
    (out / "results.md").write_text(text)
    return text


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--epochs", type=int, default=EPOCHS)
    parser.add_argument("--out", type=Path, default=HERE)
    parser.add_argument("--from-json", type=Path, default=None,
                        help="re-render the tables and plot from a saved results.json")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.from_json is not None:
        saved = json.loads(args.from_json.read_text())
        runs = {sc: {int(s): r for s, r in v.items()} for sc, v in saved["runs"].items()}
        print(report(runs, saved["meta"], args.out))
        return
    start = time.perf_counter()
    seeds = list(range(args.seeds))
    jobs = [(scenario, seed, args.epochs) for seed in seeds for scenario in SCENARIOS]
    runs = {scenario: {} for scenario in SCENARIOS}
    with multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
        for scenario, seed, out in pool.imap_unordered(run_job, jobs):
            runs[scenario][seed] = out
            print(f"{scenario} seed {seed} done ({time.perf_counter() - start:.0f} s)", flush=True)
    _, _, held_out = load("onboard")
    meta = {
        "revision": revision(), "n_seeds": len(seeds), "epochs": args.epochs,
        "jobs": args.jobs, "seconds": time.perf_counter() - start,
        "python": sys.version.split()[0], "platform": platform.platform(),
        "setup": {"rate_hz": RATE, "window": WINDOW, "horizon": HORIZON,
                  "n_segments_per_task": N_SEGMENTS, "long_horizon": LONG_H,
                  "backbone": "tcn", "backbone_params": BACKBONE, "held_out_trials": held_out,
                  "target": "ankle_angle_r", "level": "transtibial",
                  "divergence_threshold": "0.5 sd of the trial's target",
                  "command_limits": "training range of the target widened by 10 % each side",
                  "dynamics_epochs": 30, "batch_size": 100, "rehearsal_size": 3000},
    }
    print(report(runs, meta, args.out))


if __name__ == "__main__":
    main()
