"""Continual-learning strategies on real treadmill gait data (EPIC OA08): the peer anchor.

The experiment of issue 4, on which Avalanche was measured on this machine: hip angle from
the 12 IMU channels, treadmill speeds 0.4/0.6/0.8/1.0/1.2 m/s learned in that order, causal
windows of 32 samples, the first 80 % of each speed for training and the last 20 % for
testing, a 3-block TCN with 32 channels, SGD (lr 1e-3, momentum 0.9), batch 100, 5 epochs
per task, seed 0. Every strategy runs through ``TaskIncrementalRegressor`` (a strategy
object from ``skprospective.strategies``) and ``skprospective.evaluation.task_incremental``
with its default hyper-parameters; a plain torch loop trains the same network on the same
windows for a time ratio.

Writes ``results.md`` and ``results.json`` to ``--out``, by default
``benchmarks/strategies/<setting>/seed<N>/`` (``sgd_task_head/seed0/`` for the issue's
setting; ``rerun_all.sh`` names the folder of every recorded run). ``--summary`` trains
nothing: it reads every recorded run (and the Avalanche runs of
``benchmarks/strategies_avalanche/``) and writes ``summary.md``. The data has no licence;
it is read from ``../shared/datasets`` and never copied into the repository.

Usage::

    python benchmarks/strategies/run.py [--data PATH] [--seed 0] [--threads 1]
        [--strategies none,replay,...] [--no-extra] [--figure matrices.png] [--out DIR]
    python benchmarks/strategies/run.py --report-only --out DIR  # results.md from the json
    python benchmarks/strategies/run.py --summary                # summary.md, no training
"""

import argparse
import json
import math
import os
import platform
import time
from pathlib import Path

import numpy as np
import torch

from skprospective import TaskIncrementalRegressor
from skprospective._provenance import code_revision
from skprospective.datasets import load_epic_treadmill
from skprospective.estimators import TrainingDivergedError
from skprospective.evaluation import task_incremental
from skprospective.metrics import r2
from skprospective.nn import MultiTaskNet, TCNBackbone
from skprospective.preprocessing import causal_window_indices
from skprospective.strategies import STRATEGIES

HERE = Path(__file__).resolve().parent
#: The Avalanche runs the summary reads (``benchmarks/strategies_avalanche/run.py``).
AVALANCHE_RUNS = HERE.parent / "strategies_avalanche"
DEFAULT_DATA = Path(os.environ.get(
    "SKPROSPECTIVE_SHARED_DATASETS", HERE.parents[2] / "shared" / "datasets"
)) / "epic-oa08-treadmill-speeds"
SPEEDS = ("speed_0.4", "speed_0.6", "speed_0.8", "speed_1.0", "speed_1.2")
TRAIN_FRACTION = 0.8
SETUP = dict(
    backbone="tcn", backbone_params={"channels": 32, "n_blocks": 3}, window=32,
    optimizer="sgd", lr=1e-3, momentum=0.9, batch_size=100, max_epochs=5,
    rehearsal_size=3000, weight_decay=0.0,  # the paper's setting, as recorded
)
#: (row name, strategy name in ``STRATEGIES``, its parameters); defaults only, in the
#: paper's Table 1 C-D order.
RUNS = [
    ("none", "none", None),
    ("ewc", "ewc", None),
    ("si", "si", None),
    ("pnn", "pnn", None),
    ("gem", "gem", None),
    ("replay", "replay", None),
    ("noise", "noise", None),
    ("prospective", "prospective", None),
]
#: Sensitivity runs, reported apart from the headline table (defaults only there): the
#: anchor's nominal EWC λ=10 and larger penalty weights (λ=1000 is Avalanche's λ=10
#: converted by benchmarks/ewc_scale/run.py), and GEM with its whole memory at every step
#: (the original GEM; the default samples 100 per task).
EXTRA = [
    ("ewc λ=10", "ewc", {"ewc_lambda": 10.0}),
    ("ewc λ=100", "ewc", {"ewc_lambda": 100.0}),
    ("ewc λ=1000", "ewc", {"ewc_lambda": 1000.0}),
    ("ewc λ=10000", "ewc", {"ewc_lambda": 10000.0}),
    ("si c=10", "si", {"si_lambda": 10.0}),
    ("si c=100", "si", {"si_lambda": 100.0}),
    ("si c=1000", "si", {"si_lambda": 1000.0}),
    ("gem memory_batch_size=None (whole memory)", "gem", {"memory_batch_size": None}),
]
#: Avalanche on the same experiment, measured on this machine (issue 4): mean R², worst task.
AVALANCHE = {
    "replay": {"mean_r2": 0.976, "worst_r2": 0.962, "note": "3000 samples; 1.25-1.5x a plain torch loop"},
    "gem": {"mean_r2": 0.960, "note": "40-45 s for the five tasks"},
    "ewc": {"mean_r2": 0.892, "note": "lambda=10; lambda >= 30 diverged to NaN without a warning"},
    "none": {"mean_r2": 0.767, "note": "first task fell from 0.962 to 0.238"},
}


def load(data_dir):
    """Per speed, in order: (X_train, y_train, X_test, y_test)."""
    bunch = load_epic_treadmill(data_dir)
    X = bunch.data.to_numpy(dtype=np.float64)
    y = np.asarray(bunch.target, dtype=np.float64).ravel()
    task = np.asarray(bunch.task)
    tasks = {}
    for label in SPEEDS:
        Xt, yt = X[task == label], y[task == label]
        n = int(TRAIN_FRACTION * len(Xt))
        tasks[label] = (Xt[:n], yt[:n], Xt[n:], yt[n:])
    return tasks


def plain_torch_loop(tasks, seed, validation_fraction=0.2, standardise_targets=True,
                     replay=False):
    """The same network and windows as strategy "none", trained with a hand-written loop.

    Mirrors what the estimator does per task (standardisation with the first task's
    training statistics, the same time-ordered train/validation split, a new optimiser
    per task, one validation pass per epoch, one head per task or one shared head as
    ``SETUP["head"]`` says) without skorch, early stopping or anything else.
    ``standardise_targets=False`` trains on the hip angle in degrees (a diagnostic: the
    estimator always standardises, and SGD with a fixed ``lr`` takes much larger steps
    on a loss in degrees²). ``replay=True`` is a hand-written experience replay that
    trains on the same number of samples as strategy "replay": each earlier task
    contributes ``rehearsal_size // n_earlier`` windows drawn at random from its
    rehearsal pool (``SETUP["rehearsal_pool"]``), concatenated with the task's windows
    and shuffled, so the time ratio against it is the estimator's overhead alone.
    Returns the training seconds, the stage x task test R² matrix and where the loss
    first became non-finite (or None).
    """
    torch.manual_seed(seed)
    window = SETUP["window"]
    first = next(iter(tasks.values()))
    n_fit = len(first[0]) - max(1, round(validation_fraction * len(first[0])))
    x_mean, x_std = first[0][:n_fit].mean(0), first[0][:n_fit].std(0)
    y_mean, y_std = first[1][:n_fit].mean(), first[1][:n_fit].std()
    if not standardise_targets:
        y_mean, y_std = 0.0, 1.0

    def windows(X):
        xs = ((X - x_mean) / x_std).astype(np.float32)
        return torch.as_tensor(xs[causal_window_indices(len(xs), window)])

    shared = SETUP.get("head", "task") == "shared"
    net = MultiTaskNet(TCNBackbone(12, window, **SETUP["backbone_params"]), 1, 32,
                       shared_head=shared)
    seconds = 0.0
    R = np.full((len(tasks), len(tasks)), np.nan)
    diverged = None
    pools = []
    rng = np.random.default_rng(seed)
    for index, (X, y, _, _) in enumerate(tasks.values()):
        net.add_task()
        head_of = 0 if shared else index
        n_fit = len(X) - max(1, round(validation_fraction * len(X)))
        w = windows(X)
        t = torch.as_tensor(((y - y_mean) / y_std).astype(np.float32))[:, None]
        w_fit, t_fit, w_val, t_val = w[:n_fit], t[:n_fit], w[n_fit:], t[n_fit:]
        task_fit = torch.full((len(w_fit),), head_of)
        task_val = torch.full((len(w_val),), head_of)
        if replay and pools:
            share = SETUP["rehearsal_size"] // len(pools)
            drawn = [(pw[rows], pt[rows], torch.full((len(rows),), head))
                     for pw, pt, head in pools
                     for rows in [torch.as_tensor(rng.permutation(len(pw))[:share])]]
            w_fit = torch.cat([w_fit, *(d[0] for d in drawn)])
            t_fit = torch.cat([t_fit, *(d[1] for d in drawn)])
            task_fit = torch.cat([task_fit, *(d[2] for d in drawn)])
        pool_start = 0 if SETUP.get("rehearsal_pool") == "all" else n_fit
        pools.append((w[pool_start:], t[pool_start:], head_of))
        optimizer = (
            torch.optim.Adam(net.parameters(), lr=SETUP["lr"]) if SETUP["optimizer"] == "adam"
            else torch.optim.SGD(net.parameters(), lr=SETUP["lr"], momentum=SETUP["momentum"])
        )
        start = time.perf_counter()
        for _ in range(SETUP["max_epochs"]):
            net.train()
            for rows in torch.randperm(len(w_fit)).split(SETUP["batch_size"]):
                optimizer.zero_grad()
                loss = torch.nn.functional.mse_loss(net(w_fit[rows], task_fit[rows]), t_fit[rows])
                loss.backward()
                optimizer.step()
                if not torch.isfinite(loss):
                    diverged = diverged or f"task {index + 1}"
            net.eval()
            with torch.no_grad():
                torch.nn.functional.mse_loss(net(w_val, task_val), t_val)
        seconds += time.perf_counter() - start
        with torch.no_grad():
            for j, (_, _, X_te, y_te) in enumerate(tasks.values()):
                head = 0 if shared else min(j, index)
                pred = net(windows(X_te), torch.full((len(X_te),), head)).numpy().ravel()
                R[index, j] = r2(y_te, pred * y_std + y_mean) if np.isfinite(pred).all() \
                    else np.nan
    return seconds, R, diverged


def with_context(estimator, tasks):
    """Final per-task R² when each test window may reach back into the training part.

    ``task_incremental`` predicts each test set on its own, so its first ``window - 1``
    windows are padded with the first test sample; a peer that windows the whole
    recording first gives those windows their real history.
    """
    out = []
    context = SETUP["window"] - 1
    for label, (X_tr, _, X_te, y_te) in tasks.items():
        X = np.concatenate([X_tr[-context:], X_te])
        out.append(r2(y_te, estimator.predict(X, task=label)[context:]))
    return out


def summarise(result, tasks, total):
    """The numbers kept of one task-incremental run."""
    R = result.matrices["r2"]
    final = R[-1]
    strategy = result.estimator.strategy_
    rec = {
        "strategy_params": strategy.get_params(),
        "final_r2": final.tolist(),
        "mean_r2": float(final.mean()),
        "worst_r2": float(final.min()),
        "final_r2_with_context": with_context(result.estimator, tasks),
        "fr": result.forgetting.tolist(),
        "mean_fr": float(result.forgetting.mean()),
        "bwt": result.bwt.tolist(),
        "mean_bwt": float(result.bwt.mean()),
        "first_task_r2_after_each_stage": R[:, 0].tolist(),
        "r2_matrix": R.tolist(),
        "rmse_matrix": result.matrices["rmse"].tolist(),
        "fit_seconds": result.fit_seconds,
        "train_seconds": float(sum(result.fit_seconds)),
        "total_seconds": total,
        "n_parameters": sum(p.numel() for p in result.estimator.module_.parameters()),
    }
    if hasattr(strategy, "n_projected_"):
        rec["gem_projected_steps"] = [strategy.n_projected_, strategy.n_checked_]
    return rec


def md_table(rows, columns, floatfmt=".3f"):
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for row in rows:
        cells = [format(v, floatfmt) if isinstance(v, float) else str(v) for v in row]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def revision():
    """Short git commit of the code that produced the numbers (+ "-dirty" if edited)."""
    return code_revision(HERE)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--strategies", default=",".join(name for name, _, _ in RUNS))
    parser.add_argument("--no-extra", dest="extra", action="store_false",
                        help="skip the sensitivity runs")
    parser.add_argument("--figure", type=Path, default=None,
                        help="also save the R² matrices of every strategy as one figure")
    parser.add_argument("--out", type=Path, default=None,
                        help="folder for results.json and results.md (default: "
                             "benchmarks/strategies/<setting>/seed<N>/, see setting_name)")
    parser.add_argument("--optimizer", choices=["sgd", "adam"], default=SETUP["optimizer"],
                        help="the estimators' optimiser (the anchor uses SGD)")
    parser.add_argument("--lr", type=float, default=SETUP["lr"])
    parser.add_argument("--rehearsal-pool", choices=["validation", "all"], default="validation",
                        help="which steps the reservoir samples (estimator default: validation)")
    parser.add_argument("--head", choices=["task", "shared"], default="task",
                        help="one head per task (estimator default) or one shared head")
    parser.add_argument("--validation-fraction", type=float, default=0.2,
                        help="the estimators' validation_fraction (their default 0.2)")
    parser.add_argument("--strategy-params", type=json.loads, default={},
                        help='JSON mapping strategy name -> parameters of its object for the '
                             'headline runs, e.g. \'{"ewc": {"ewc_lambda": 50}}\'')
    parser.add_argument("--no-plain", dest="plain", action="store_false",
                        help="skip the plain torch loop (its numbers are then missing)")
    parser.add_argument("--merge", action="store_true",
                        help="update the strategies run here in an existing results.json "
                             "of --out instead of replacing the file")
    parser.add_argument("--report-only", action="store_true",
                        help="rewrite results.md of --out from its results.json without training")
    parser.add_argument("--summary", action="store_true",
                        help="no training: write summary.md from every recorded results.json")
    args = parser.parse_args(argv)
    if args.summary:
        text = render_summary()
        (HERE / "summary.md").write_text(text)
        print(text)
        return
    if args.out is None:
        args.out = HERE / setting_name(args) / f"seed{args.seed}"
    if args.report_only:
        out = json.loads((args.out / "results.json").read_text())
        (args.out / "results.md").write_text(report(out) + "\n")
        return
    if not args.data.is_dir():
        raise SystemExit(f"data folder not found: {args.data} (set SKPROSPECTIVE_SHARED_DATASETS)")
    torch.set_num_threads(args.threads)
    SETUP.update(optimizer=args.optimizer, lr=args.lr,
                 validation_fraction=args.validation_fraction,
                 rehearsal_pool=args.rehearsal_pool, head=args.head)
    args.out.mkdir(parents=True, exist_ok=True)
    wanted = args.strategies.split(",")
    tasks = load(args.data)
    results, records, extra = {}, {}, {}
    runs = [(r, False) for r in RUNS if r[0] in wanted]
    if args.extra:
        runs += [(r, True) for r in EXTRA]
    for (name, strategy, params), is_extra in runs:
        if not is_extra and strategy in args.strategy_params:
            params = {**(params or {}), **args.strategy_params[strategy]}
        est = TaskIncrementalRegressor(strategy=STRATEGIES[strategy](**(params or {})),
                                       random_state=args.seed, **SETUP)
        start = time.perf_counter()
        try:
            result = task_incremental(est, tasks)
        except TrainingDivergedError as exc:
            (extra if is_extra else records)[name] = {
                "strategy": strategy, "strategy_params": params, "diverged": str(exc),
                "seconds_until_error": time.perf_counter() - start}
            print(f"{name:12s} diverged: {exc}", flush=True)
            continue
        total = time.perf_counter() - start
        rec = summarise(result, tasks, total)
        rec["strategy"] = strategy
        (extra if is_extra else records)[name] = rec
        if not is_extra:
            results[name] = result
        print(f"{name:12s} mean R² {rec['mean_r2']:.3f} worst {rec['worst_r2']:.3f} "
              f"FR {rec['mean_fr']:.3f} train {rec['train_seconds']:.1f} s", flush=True)
    plain = {}
    variants = (("standardised", True, False), ("degrees", False, False),
                ("standardised, replay", True, True))
    for key, standardise, replay in variants[: 3 * args.plain]:
        seconds, R, diverged = plain_torch_loop(tasks, args.seed, args.validation_fraction,
                                                standardise_targets=standardise, replay=replay)
        plain[key] = {"train_seconds": seconds, "r2_matrix": R.tolist(), "diverged": diverged,
                      "final_r2": R[-1].tolist(), "mean_r2": float(R[-1].mean()),
                      "first_task_r2_after_each_stage": R[:, 0].tolist()}
        print(f"plain torch loop ({key} targets): {seconds:.1f} s, "
              f"mean R² {R[-1].mean():.3f}, first task {R[0, 0]:.3f} -> {R[-1, 0]:.3f}"
              + (f", loss non-finite from {diverged}" if diverged else ""), flush=True)

    out = {
        "setup": {**SETUP, "speeds": SPEEDS, "train_fraction": TRAIN_FRACTION,
                  "seed": args.seed, "torch_threads": args.threads,
                  "target": "Hip Angle", "inputs": "12 IMU channels"},
        "strategies": records,
        "sensitivity": extra,
        "plain_torch_loop": plain,
        "avalanche_anchor": AVALANCHE,
        "machine": {"python": platform.python_version(), "torch": torch.__version__,
                    "cpu_count": os.cpu_count(), "revision": revision()},
    }
    if args.merge and (args.out / "results.json").exists():
        old = json.loads((args.out / "results.json").read_text())
        merged = {**old["strategies"], **records}
        out["strategies"] = {k: merged[k] for k in [*old["strategies"], *records] if k in merged}
        out["sensitivity"] = {**old["sensitivity"], **extra}
        out["plain_torch_loop"] = plain or old["plain_torch_loop"]
        out["machine"]["merged_into"] = old["machine"].get("revision")
    (args.out / "results.json").write_text(json.dumps(out, indent=2) + "\n")
    (args.out / "results.md").write_text(report(out) + "\n")
    if args.figure is not None:
        save_figure(results, args.figure)
    print(f"wrote {args.out / 'results.json'} and {args.out / 'results.md'}")


def setting_name(args):
    """The default results folder of a setting: ``<optimizer>[_lr<lr>]_<head>_head[_all_pool]``.

    The issue's setting is ``sgd_task_head``. The recorded runs with other settings (or
    other strategy parameters) are written where ``rerun_all.sh`` says with ``--out``.
    """
    lr = "" if args.lr == 1e-3 else f"_lr{args.lr:g}"
    pool = "_all_pool" if args.rehearsal_pool == "all" else ""
    return f"{args.optimizer}{lr}_{args.head}_head{pool}"


def _row(name, rec, plain):
    if "diverged" in rec:
        return [name, "diverged: TrainingDivergedError"] + [""] * 10
    return [name, *rec["final_r2"], rec["mean_r2"], rec["worst_r2"], rec["mean_fr"],
            rec["mean_bwt"], f"{rec['train_seconds']:.1f}", f"{rec['train_seconds'] / plain:.2f}"]


def report(out):
    speeds = [s.replace("speed_", "") for s in SPEEDS]
    plain = out["plain_torch_loop"].get("standardised", {"train_seconds": float("nan")})
    columns = ["strategy", *[f"R² {s}" for s in speeds], "mean R²", "worst R²", "mean FR",
               "mean BWT", "train s", "× plain loop"]
    done = {k: v for k, v in out["strategies"].items() if "diverged" not in v}
    table = md_table([_row(n, r, plain["train_seconds"]) for n, r in out["strategies"].items()],
                     columns)
    extra_table = md_table(
        [_row(n, r, plain["train_seconds"]) for n, r in out["sensitivity"].items()], columns)
    fr_table = md_table([[n, *r["fr"]] for n, r in done.items()],
                        ["strategy", *[f"FR({s})" for s in speeds[:-1]]])
    ctx_table = md_table(
        [[n, *r["final_r2_with_context"], float(np.mean(r["final_r2_with_context"]))]
         for n, r in done.items()], ["strategy", *[f"R² {s}" for s in speeds], "mean R²"])
    first_rows = [[n, *r["first_task_r2_after_each_stage"]] for n, r in done.items()]
    for key, rec in out["plain_torch_loop"].items():
        first_rows.append([f"plain loop, {key} targets", *rec["first_task_r2_after_each_stage"]])
    first_table = md_table(first_rows, ["strategy", *[f"after {s}" for s in speeds]])
    plain_table = md_table(
        [[f"{key} targets", *rec["final_r2"], rec["mean_r2"], f"{rec['train_seconds']:.1f}",
          rec["diverged"] or "no"] for key, rec in out["plain_torch_loop"].items()],
        ["plain torch loop", *[f"R² {s}" for s in speeds], "mean R²", "train s",
         "loss became NaN/inf"])
    anchor_rows = []
    for name, ref in AVALANCHE.items():
        ours = done.get(name)
        anchor_rows.append([
            name, ref["mean_r2"], ref.get("worst_r2", "–"),
            ours["mean_r2"] if ours else "–", ours["worst_r2"] if ours else "–",
            f"{ours['train_seconds']:.1f} s" if ours else "–", ref["note"],
        ])
    anchor_table = md_table(anchor_rows, ["strategy", "Avalanche mean R²", "Avalanche worst",
                                          "ours mean R²", "ours worst", "our train time",
                                          "Avalanche note"])
    gem = [f"{r['gem_projected_steps'][0]} of {r['gem_projected_steps'][1]} ({n})"
           for n, r in {**done, **out["sensitivity"]}.items() if "gem_projected_steps" in r]
    plain_replay = out["plain_torch_loop"].get("standardised, replay")
    ours_replay = done.get("replay")
    like_for_like = (
        f"Like for like, strategy replay took {ours_replay['train_seconds']:.1f} s against "
        f"{plain_replay['train_seconds']:.1f} s for a hand-written replay loop on the same "
        f"number of samples: {ours_replay['train_seconds'] / plain_replay['train_seconds']:.2f}x "
        "(the estimator's overhead alone; the ratio to the plain loop without rehearsal "
        "mostly counts the extra rehearsal samples per epoch)."
        if plain_replay and ours_replay else ""
    )
    setup = out["setup"]
    machine = out["machine"]
    return f"""# Strategies on EPIC OA08, five speeds in sequence (generated by `run.py`)

Hip angle from {setup['inputs']}; speeds {', '.join(speeds)} m/s learned in that order; causal windows of {setup['window']}; the first {setup['train_fraction']:.0%} of each speed for training (the estimator keeps its last {setup['validation_fraction']:.0%} for early stopping; rehearsal pool: {setup.get('rehearsal_pool', 'validation')} steps; {setup.get('head', 'task')} head{'s' if setup.get('head', 'task') == 'task' else ''}), the last 20 % for testing; TCN 3 blocks × 32 channels; {setup['optimizer'].upper()} lr {setup['lr']:g} (momentum {setup['momentum']} for SGD), batch {setup['batch_size']}, {setup['max_epochs']} epochs per task; rehearsal budget {setup['rehearsal_size']}; seed {setup['seed']}; {setup['torch_threads']} torch thread(s); code {machine['revision']}{' (' + machine['note'] + ')' if machine.get('note') else ''}, torch {machine['torch']}. Every strategy with its default hyper-parameters (see `results.json`). See `benchmarks/strategies/README.md` for what the numbers say.

## Per-task test R² after the last task, forgetting and time

{table}

"train s" is the summed `partial_fit` time of the five stages; "× plain loop" divides it by
a hand-written torch loop training the same network on the same windows with no strategy
({plain['train_seconds']:.1f} s). FR and BWT come from the RMSE matrix (Dey et al.,
appendix): FR(t) = (ε_T(t) − ε_t(t)) / ε_t(t), lower is better; BWT(t) = mean over j < t of
ε_j(j) − ε_t(j), higher is better. Steps GEM projected: {'; '.join(gem) or '–'}.
{like_for_like}

## Forgetting ratio per task

{fr_table}

## The first task (0.4 m/s) after each stage

{first_table}

## Against the Avalanche anchor (issue 4, same experiment, same machine)

{anchor_table}

## Sensitivity runs (other settings than the defaults, to read the defaults above)

{extra_table}

## The plain torch loop

{plain_table}

## Final R² with the test windows' real history

`task_incremental` predicts each test set on its own, so its first 31 windows are padded
with the first test sample. With the 31 preceding training samples as context:

{ctx_table}
"""


def save_figure(results, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from skprospective.evaluation import plot_task_matrix

    fig, axes = plt.subplots(2, 4, figsize=(20, 8))
    for ax, (name, result) in zip(axes.ravel(), results.items()):
        plot_task_matrix(result, ax=ax)
        ax.set_title(name)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


# --- the summary (``--summary``): every recorded run side by side, no training -------------

# The issue's Avalanche numbers (issue 4), recorded before this project measured Avalanche
# itself; kept as given.
AVALANCHE_ISSUE = {
    "replay": (0.976, 0.962), "gem": (0.960, None), "ewc": (0.892, None), "none": (0.767, None),
}
AVALANCHE_NAMES = {
    "none": "Naive", "replay": "Replay (mem_size=3000)", "gem": "GEM (patterns_per_exp=600)",
    "ewc": "EWC (lambda=10, separate)",
}
SUMMARY_COLUMNS = ["none", "ewc", "si", "pnn", "gem", "replay", "noise", "prospective"]


def load_run(path):
    """A recorded ``results.json`` (``path`` relative to this folder), or None if missing."""
    path = HERE / path
    return json.loads(path.read_text()) if path.exists() else None


def seed_runs(setting, seeds=range(3)):
    return [load_run(f"{setting}/seed{i}/results.json") for i in seeds]


def fmt(value, digits=3):
    if value is None:
        return "–"
    if isinstance(value, float) and math.isnan(value):
        return "NaN"
    return f"{value:.{digits}f}"


def table(rows, columns):
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def record(run, name, sensitivity=None):
    """One strategy's record of a run, or of one of its sensitivity settings."""
    if run is None:
        return None
    return run["sensitivity"].get(sensitivity) if sensitivity else run["strategies"].get(name)


def score(rec):
    """'mean / worst' of a record; a diverged record says where."""
    if rec is None:
        return "–"
    if "diverged" in rec:
        return "diverged (`TrainingDivergedError`)"
    return f"{fmt(rec['mean_r2'])} / {fmt(rec['worst_r2'])}"


def mean_score(recs):
    """'**mean** / worst' averaged over seeds; "–" unless every seed finished."""
    if not recs or any(r is None or "diverged" in r for r in recs):
        return "–"
    mean = sum(r["mean_r2"] for r in recs) / len(recs)
    worst = sum(r["worst_r2"] for r in recs) / len(recs)
    return f"**{fmt(mean)}** / {fmt(worst)}"


def run_revision(run):
    return run["machine"]["revision"] if run else "–"


def shared_head_table():
    """Shared head, Adam, whole-task pool, seeds 0-2: the model Avalanche trains."""
    seeds = seed_runs("adam_shared_head_all_pool")
    pnn_seeds = seed_runs("adam_task_head_all_pool")
    avalanche = load_run("timing/avalanche/round1/results.json")
    avalanche_adam = [load_run(AVALANCHE_RUNS / f"adam/seed{i}/results.json") for i in range(3)]
    # Seed 0 ran the defaults plus sensitivity settings; seeds 1-2 ran the weights of 1000
    # as their headline EWC/SI, so seed 0's come from its sensitivity runs.
    rows_spec = [
        ("replay (3000)", "replay", [("replay", None)] * 3, seeds),
        ("GEM", "gem", [("gem", None)] * 3, seeds),
        ("EWC λ=1000 (Avalanche's λ=10 converted)", "ewc",
         [("ewc", "ewc λ=1000"), ("ewc", None), ("ewc", None)], seeds),
        ("none", "none", [("none", None)] * 3, seeds),
        ("SI c=1000", None, [("si", "si c=1000"), ("si", None), ("si", None)], seeds),
        ("noise", None, [("noise", None)] * 3, seeds),
        ("prospective", None, [("prospective", None)] * 3, seeds),
        ("PNN (`head=\"task\"`, which it needs)", None, [("pnn", None)] * 3, pnn_seeds),
    ]
    rows = []
    for label, peer, picks, runs in rows_spec:
        recs = [record(run, name, sens) for run, (name, sens) in zip(runs, picks)]
        cells = [score(r) for r in recs]
        cells.append(mean_score(recs))
        issue = AVALANCHE_ISSUE.get(peer)
        cells.append(f"{fmt(issue[0])} / {fmt(issue[1])}" if issue else "–")
        measured = avalanche and peer and avalanche["results"].get(AVALANCHE_NAMES[peer])
        cells.append(f"{fmt(measured['mean_r2'])} / {fmt(measured['worst_r2'])}"
                     if measured else "–")
        cells.append(mean_score([run and run["results"].get(AVALANCHE_NAMES[peer])
                                 for run in avalanche_adam]) if peer else "–")
        rows.append([label, *cells])
    header = ["strategy", "seed 0", "seed 1", "seed 2", "mean over seeds",
              "Avalanche (issue)", "Avalanche re-measured, SGD, seed 0",
              "Avalanche, Adam lr 1e-3, mean over seeds 0–2"]
    revs = sorted({run_revision(r) for r in seeds + pnn_seeds})
    return table(rows, header), revs


def settings_table():
    """Seed 0, every setting that was run, each strategy at its run's headline parameters."""
    runs = [
        ("SGD 1e-3, task heads, validation pool (the issue's setting, defaults)",
         load_run("sgd_task_head/seed0/results.json")),
        ("Adam 1e-3, task heads, validation pool (the estimator's defaults)",
         load_run("adam_task_head/seed0/results.json")),
        ("Adam, task heads, whole-task pool", load_run("adam_task_head_all_pool/seed0/results.json")),
        ("Adam, shared head, whole-task pool",
         load_run("adam_shared_head_all_pool/seed0/results.json")),
        ("SGD 1e-3, shared head, whole-task pool", load_run("timing/ours/round1/results.json")),
        ("SGD 1e-3, shared head, whole-task pool, EWC λ=1000",
         load_run("timing/ours_ewc/round1/results.json")),
        ("SGD lr 1e-3·σ² = 0.0791, shared head, whole-task pool (EWC λ=1000)",
         load_run("sgd_lr0.0791_shared_head_all_pool/seed0/results.json")),
        ("the same, EWC λ=400 (`../ewc_scale/results.md`'s conversion for this optimiser)",
         load_run("sgd_lr0.0791_shared_head_all_pool_ewc_lambda400/seed0/results.json")),
    ]
    rows = []
    for label, run in runs:
        rows.append([label, *[score(record(run, s)) for s in SUMMARY_COLUMNS], run_revision(run)])
    return table(rows, ["setting (mean / worst R²)", *SUMMARY_COLUMNS, "code"])


def sensitivity_table():
    runs = [("SGD, task heads, validation pool", load_run("sgd_task_head/seed0/results.json")),
            ("Adam, shared head, whole-task pool",
             load_run("adam_shared_head_all_pool/seed0/results.json"))]
    names = []
    for _, run in runs:
        for key in (run or {}).get("sensitivity", {}):
            if key not in names:
                names.append(key)
    rows = [[key, *[score(record(run, None, key)) for _, run in runs]] for key in names]
    return table(rows, ["setting (seed 0)", *[label for label, _ in runs]])


def optimizer_reset_table():
    """Avalanche's hand-written loop (Adam): one optimiser kept, or a new one per task."""
    rows = []
    for label, setting in (("one optimiser kept (Avalanche)", "adam_plain"),
                           ("a new optimiser per task (skprospective)", "adam_plain_fresh")):
        runs = [load_run(AVALANCHE_RUNS / f"{setting}/seed{i}/results.json") for i in range(3)]
        recs = [run["results"]["plain torch loop"] if run else None for run in runs]
        rows.append([label, *[score(r) for r in recs]])
    return table(rows, ["no strategy, hand-written loop, Adam", "seed 0", "seed 1", "seed 2"])


def timing_table():
    """One session, the two libraries interleaved: train seconds per round and the median."""
    n_rounds = len(list((HERE / "timing" / "ours").glob("round*/results.json")))
    rounds = range(1, n_rounds + 1)
    ours = [load_run(f"timing/ours/round{i}/results.json") for i in rounds]
    ours_ewc = [load_run(f"timing/ours_ewc/round{i}/results.json") for i in rounds]
    theirs = [load_run(f"timing/avalanche/round{i}/results.json") for i in rounds]

    def ours_s(run, name):
        rec = run and run["strategies"].get(name)
        return rec["train_seconds"] if rec and "train_seconds" in rec else None

    def plain_s(run, key):
        rec = run and run["plain_torch_loop"].get(key)
        return rec["train_seconds"] if rec else None

    def theirs_s(run, key):
        rec = run and run["results"].get(key)
        return rec["train_seconds"] if rec else None

    def median(values):
        values = sorted(v for v in values if v is not None)
        if not values:
            return None
        mid = len(values) // 2
        return values[mid] if len(values) % 2 else (values[mid - 1] + values[mid]) / 2

    def pairs(refs, times):
        cells = ["–" if a is None or b is None else f"{a:.1f} / {b:.1f} s ({b / a:.2f}×)"
                 for a, b in zip(refs, times)]
        ratios = [b / a for a, b in zip(refs, times) if a is not None and b is not None]
        ratio = median(ratios)
        return [*cells, "–" if ratio is None else f"{ratio:.2f}×"]

    def singles(times):
        med = median(times)
        return [*("–" if t is None else f"{t:.1f} s" for t in times),
                "–" if med is None else f"{med:.1f} s"]

    rows = [
        ["ours: plain torch loop / none",
         *pairs([plain_s(r, "standardised") for r in ours], [ours_s(r, "none") for r in ours])],
        ["ours: hand-written replay loop on the same samples / replay",
         *pairs([plain_s(r, "standardised, replay") for r in ours],
                [ours_s(r, "replay") for r in ours])],
        ["Avalanche: plain torch loop / Naive",
         *pairs([theirs_s(r, "plain torch loop") for r in theirs],
                [theirs_s(r, "Naive") for r in theirs])],
        ["Avalanche: hand-written ER loop / Replay",
         *pairs([theirs_s(r, "plain ER loop") for r in theirs],
                [theirs_s(r, "Replay (mem_size=3000)") for r in theirs])],
        ["ours: replay", *singles([ours_s(r, "replay") for r in ours])],
        ["Avalanche: Replay", *singles([theirs_s(r, "Replay (mem_size=3000)") for r in theirs])],
        ["ours: GEM", *singles([ours_s(r, "gem") for r in ours])],
        ["Avalanche: GEM", *singles([theirs_s(r, "GEM (patterns_per_exp=600)") for r in theirs])],
        ["ours: EWC λ=1000", *singles([ours_s(r, "ewc") for r in ours_ewc])],
        ["Avalanche: EWC λ=10", *singles([theirs_s(r, "EWC (lambda=10, separate)")
                                          for r in theirs])],
    ]
    revs = sorted({run_revision(r) for r in ours + ours_ewc})
    torch_versions = sorted({r["machine"]["torch"] for r in theirs if r})
    header = ["", *[f"round {i}" for i in rounds], "median"]
    return table(rows, header), revs, torch_versions


def render_summary():
    """The text of ``summary.md`` from the recorded results."""
    shared, shared_revs = shared_head_table()
    timing, timing_revs, av_torch = timing_table()
    text = f"""# Strategy benchmark: every recorded run side by side (generated by `run.py --summary`)

EPIC OA08, hip angle from the 12 IMU channels, speeds 0.4 → 1.2 m/s in sequence, causal
windows of 32, first 80 % of each speed for training, last 20 % for testing, 3-block TCN
(32 channels), batch 100, 5 epochs per task, rehearsal budget 3000, one torch thread.
Each cell is the mean / worst per-task test R² after the fifth speed. Every number below
is read from a `<setting>/seed<N>/results.json` or `timing/<what>/round<N>/results.json` in
this folder or from `../strategies_avalanche/<setting>/seed<N>/results.json`
(`rerun_all.sh` writes them all); the code revision of each run is given.

## Against Avalanche: one shared head, Adam lr 1e-3, whole-task rehearsal pool, seeds 0–2

{shared}

Code: {', '.join(shared_revs)}. Avalanche re-measured: `timing/avalanche/round1/results.json`
(SGD lr 1e-3 momentum 0.9 on the target in degrees, the issue's recipe) and
`../strategies_avalanche/adam/seed0|1|2/results.json` (`../strategies_avalanche/run.py
--optimizer adam`: the same optimiser as ours, like for like; EWC there is Avalanche's
λ=10, the value ours is converted from).

Our "none" forgets more than Avalanche's Naive with the same optimiser. A new optimiser
per task (our `partial_fit`; Avalanche keeps one) is not the reason:

{optimizer_reset_table()}

## Every setting, seed 0

{settings_table()}

Each run's headline parameters are its strategies' defaults (EWC λ=2, SI c=1) except where
the row says otherwise; the SGD shared-head rows ran none, replay and GEM (and EWC in its own
row) only.

## Sensitivity runs, seed 0

{sensitivity_table()}

## Time, one session: ours and Avalanche interleaved (SGD lr 1e-3, shared head)

{timing}

"a / b s (r×)": a reference loop's train seconds, the strategy's, and their ratio (the
median column is the median ratio). Our
code: {', '.join(timing_revs)}; Avalanche 0.6.0 on torch {', '.join(av_torch) or '–'}.
The work is not identical (see `README.md`): the like-for-like number is each library's
ratio to its own hand-written loop.
"""
    return text


if __name__ == "__main__":
    main()
