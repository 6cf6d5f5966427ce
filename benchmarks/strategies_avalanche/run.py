"""Avalanche baseline of the EPIC treadmill experiment (issue 4), standalone.

Run it with a venv that has avalanche-lib, torch and pandas; it does not import
skprospective. Hip angle (degrees, not standardised) from the 12 IMU channels
(standardised with the first speed's training mean/std), speeds 0.4/0.6/0.8/1.0/1.2 m/s
learned in that order (one Avalanche experience each), causal windows of 32 samples whose
first 31 positions of each split are left-edge padded with the split's first sample (as
``skprospective.preprocessing.causal_window_indices`` does), first 80 % of each speed for
training, last 20 % for testing, a 3-block TCN with 32 channels and one shared two-layer
head (hidden 32), SGD lr 1e-3 momentum 0.9 (or Adam lr 1e-3 with ``--optimizer adam``),
batch 100, 5 epochs per experience, MSE,
seed 0, one torch thread. Only the training calls are timed. Writes ``results.json``
(every number) and ``results.md`` to ``--out``, by default
``benchmarks/strategies_avalanche/<optimizer>[_plain][_fresh]/seed<N>/``; the SGD runs of
the timing session go to ``benchmarks/strategies/timing/avalanche/round<N>/``
(``benchmarks/strategies/rerun_all.sh``). The data has no licence; it is read from
``../shared/datasets`` and never copied into the repository.

Usage (Avalanche needs torchvision, and PyPI's torchvision does not load beside the CPU
build of torch 2.13.0, so the Avalanche venv has torch 2.14.1 + torchvision 0.29.1)::

    /tmp/avvenv214/bin/python benchmarks/strategies_avalanche/run.py [--data PATH] [--optimizer adam] [--out DIR]
    python benchmarks/strategies_avalanche/run.py --plain-only  # hand-written loops only, any torch
    python benchmarks/strategies_avalanche/run.py --report-only --out DIR  # results.md from the json
"""

import argparse
import json
import os
import platform
import random
import subprocess
import time
import warnings
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from torch import nn

HERE = Path(__file__).resolve().parent
DEFAULT_DATA = Path(os.environ.get(
    "SKPROSPECTIVE_SHARED_DATASETS", HERE.parents[2] / "shared" / "datasets"
)) / "epic-oa08-treadmill-speeds"
FILES = ("OA08_04.csv", "OA08_06.csv", "OA08_08.csv", "OA08_10.csv", "OA08_12.csv")
# The 12 IMU columns in file order, as load_epic_treadmill keeps them (Gait Percent and
# Speed dropped); target Hip Angle.
IMU = [f"{s} {k} {a}" for s in ("Thigh", "Trunk") for k in ("Acc", "Gyro") for a in "XYZ"]
TARGET = "Hip Angle"
WINDOW, TRAIN_FRACTION, BATCH, EPOCHS, LR, MOMENTUM = 32, 0.8, 100, 5, 1e-3, 0.9
MEM_SIZE, GEM_PER_EXP, EWC_LAMBDA = 3000, 600, 10.0


# --- the network: a copy of skprospective.nn.TCNBackbone and skprospective.nn.FeedForwardHead ---
class CausalConv1d(nn.Conv1d):
    def __init__(self, in_channels, out_channels, kernel_size, dilation=1):
        super().__init__(in_channels, out_channels, kernel_size, dilation=dilation)
        self.left_pad = (kernel_size - 1) * dilation

    def forward(self, x):
        return super().forward(nn.functional.pad(x, (self.left_pad, 0)))


class TemporalBlock(nn.Module):
    def __init__(self, in_channels, out_channels, kernel_size, dilation):
        super().__init__()
        self.conv1 = CausalConv1d(in_channels, out_channels, kernel_size, dilation)
        self.conv2 = CausalConv1d(out_channels, out_channels, kernel_size, dilation)
        self.skip = (nn.Conv1d(in_channels, out_channels, 1)
                     if in_channels != out_channels else nn.Identity())

    def forward(self, x):
        out = torch.relu(self.conv2(torch.relu(self.conv1(x))))
        return torch.relu(out + self.skip(x))


class TCNRegressor(nn.Module):
    """TCNBackbone(channels=32, n_blocks=3, kernel_size=3) + Linear-ReLU-Linear head."""

    def __init__(self, n_features, channels=32, n_blocks=3, kernel_size=3, hidden=32):
        super().__init__()
        self.blocks = nn.Sequential(*[
            TemporalBlock(n_features if i == 0 else channels, channels, kernel_size, 2**i)
            for i in range(n_blocks)
        ])
        self.head = nn.Sequential(nn.Linear(channels, hidden), nn.ReLU(), nn.Linear(hidden, 1))

    def forward(self, x):  # (batch, window, features) -> (batch, 1)
        return self.head(self.blocks(x.transpose(1, 2))[:, :, -1])


# --- data ---
def windows(X):
    """Causal windows (n, WINDOW, features), left-edge padded: window t ends at sample t."""
    idx = np.maximum(np.arange(len(X))[:, None] + np.arange(-(WINDOW - 1), 1)[None, :], 0)
    return torch.tensor(X[idx], dtype=torch.float32)


def load(folder):
    """Per speed: (train windows, train targets, test windows, test targets) as tensors."""
    frames = [pd.read_csv(Path(folder) / name) for name in FILES]
    splits = [(f[IMU].to_numpy(np.float64), f[TARGET].to_numpy(np.float64)) for f in frames]
    n0 = int(TRAIN_FRACTION * len(splits[0][0]))
    mean, std = splits[0][0][:n0].mean(0), splits[0][0][:n0].std(0)
    tasks = []
    for X, y in splits:
        n = int(TRAIN_FRACTION * len(X))
        Xs = (X - mean) / std
        y = torch.tensor(y, dtype=torch.float32)[:, None]
        tasks.append((windows(Xs[:n]), y[:n], windows(Xs[n:]), y[n:]))
    return tasks


def r2(y, pred):
    y, pred = y.numpy().ravel().astype(np.float64), pred.numpy().ravel().astype(np.float64)
    if not np.isfinite(pred).all():
        return float("nan")
    return float(1.0 - ((y - pred) ** 2).sum() / ((y - y.mean()) ** 2).sum())


@torch.no_grad()
def evaluate(model, tasks):
    model.eval()
    return [r2(y_te, model(x_te)) for _, _, x_te, y_te in tasks]


def seed_all(seed):
    random.seed(seed)  # Avalanche draws from `random` and torch only
    torch.manual_seed(seed)


# --- hand-written loops (no Avalanche) ---
def make_optimizer(model, name):
    """SGD with momentum (the issue's recipe) or Adam, both at LR."""
    if name == "adam":
        return torch.optim.Adam(model.parameters(), lr=LR)
    return torch.optim.SGD(model.parameters(), lr=LR, momentum=MOMENTUM)


def plain_loop(tasks, seed, replay=False, optimizer="sgd", fresh_optimizer=False):
    """Same model and optimiser; one optimiser for the whole run, as Avalanche keeps it.

    ``replay=True`` mimics Avalanche's Replay: an experience-balanced buffer of MEM_SIZE
    training windows (a uniform random subset of each experience, shrunk as experiences
    arrive), and from the second experience on every minibatch of BATCH current windows is
    concatenated with BATCH windows cycled from the shuffled buffer.
    """
    seed_all(seed)
    model = TCNRegressor(12)
    opt = make_optimizer(model, optimizer)
    pools, R, seconds = [], [], 0.0
    for x, y, _, _ in tasks:
        start = time.perf_counter()
        if fresh_optimizer:  # a new optimiser per experience, as skprospective's partial_fit
            opt = make_optimizer(model, optimizer)
        model.train()
        if replay and pools:  # the buffer: the first `size` windows of each pool's permutation
            k = len(pools)
            sizes = [MEM_SIZE // k + (i < MEM_SIZE % k) for i in range(k)]
            picks = [(px[order[:s]], py[order[:s]]) for (px, py, order), s in zip(pools, sizes)]
            mem_x, mem_y = torch.cat([p[0] for p in picks]), torch.cat([p[1] for p in picks])
            mem_order, cursor = torch.randperm(len(mem_x)), 0
        for _ in range(EPOCHS):
            for rows in torch.randperm(len(x)).split(BATCH):
                bx, by = x[rows], y[rows]
                if replay and pools:
                    if cursor + BATCH > len(mem_order):
                        mem_order, cursor = torch.randperm(len(mem_x)), 0
                    m = mem_order[cursor:cursor + BATCH]
                    cursor += BATCH
                    bx, by = torch.cat([bx, mem_x[m]]), torch.cat([by, mem_y[m]])
                opt.zero_grad()
                loss = nn.functional.mse_loss(model(bx), by)
                loss.backward()
                opt.step()
        if replay:  # after the experience, as ReplayPlugin.after_training_exp
            pools.append((x, y, torch.randperm(len(x))))
        seconds += time.perf_counter() - start
        R.append(evaluate(model, tasks))
    return seconds, R


# --- Avalanche ---
def avalanche_runs(tasks, seed, optimizer="sgd"):
    # Imported here so that --plain-only runs in a venv whose torchvision cannot load.
    from avalanche.benchmarks.scenarios.dataset_scenario import benchmark_from_datasets
    from avalanche.benchmarks.utils import DataAttribute, make_avalanche_dataset
    from avalanche.training import EWC, GEM, Naive, Replay
    from avalanche.training.plugins import EvaluationPlugin

    def dataset(x, y):
        tl = DataAttribute(torch.zeros(len(x), dtype=torch.long), "targets_task_labels",
                           use_in_getitem=True)
        return make_avalanche_dataset(torch.utils.data.TensorDataset(x, y),
                                      data_attributes=[tl])

    bench = benchmark_from_datasets(train=[dataset(x, y) for x, y, _, _ in tasks],
                                    test=[dataset(x, y) for _, _, x, y in tasks])
    strategies = {
        "Naive": (Naive, {}),
        f"Replay (mem_size={MEM_SIZE})": (Replay, {"mem_size": MEM_SIZE}),
        f"EWC (lambda={EWC_LAMBDA:g}, separate)": (EWC, {"ewc_lambda": EWC_LAMBDA,
                                                         "mode": "separate"}),
        f"GEM (patterns_per_exp={GEM_PER_EXP})": (GEM, {"patterns_per_exp": GEM_PER_EXP}),
    }
    out = {}
    for name, (cls, kwargs) in strategies.items():
        seed_all(seed)
        model = TCNRegressor(12)
        with warnings.catch_warnings():  # an empty evaluator warns that nothing is logged
            warnings.filterwarnings("ignore", "No loggers specified")
            evaluator = EvaluationPlugin(loggers=[])
        strategy = cls(model=model, optimizer=make_optimizer(model, optimizer),
                       criterion=nn.MSELoss(), train_mb_size=BATCH, train_epochs=EPOCHS,
                       eval_mb_size=1000, device="cpu", evaluator=evaluator, eval_every=-1,
                       **kwargs)
        seconds, R = 0.0, []
        for exp in bench.train_stream:
            start = time.perf_counter()
            strategy.train(exp, eval_streams=[])
            seconds += time.perf_counter() - start
            R.append(evaluate(model, tasks))
        out[name] = (seconds, R)
        print(f"{name}: {seconds:.1f} s, mean R² {np.mean(R[-1]):.3f}", flush=True)
    return out


def summary(seconds, R):
    final = R[-1]
    nan_stages = [i + 1 for i, row in enumerate(R) if not np.isfinite(row).all()]
    return {"diverged_from_stage": nan_stages[0] if nan_stages else None,
            "mean_r2": float(np.mean(final)), "worst_r2": float(np.min(final)),
            "final_r2": final, "first_task_own_stage": R[0][0], "first_task_last": final[0],
            "train_seconds": seconds, "r2_matrix": R}


def revision():
    """Short git commit of the checkout (+ "-dirty" if skprospective/ or this file has edits).

    A standalone copy of ``skprospective._provenance.code_revision``: this script runs in a
    venv without skprospective.
    """
    def git(*args):
        return subprocess.run(["git", "-C", str(HERE), *args], capture_output=True, text=True,
                              check=True).stdout.strip()

    try:
        root = Path(git("rev-parse", "--show-toplevel"))
        dirty = git("status", "--porcelain", "--", str(root / "skprospective"), str(HERE))
        return git("rev-parse", "--short", "HEAD") + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def markdown(out):
    """``results.md``: the table the run printed, with its setup."""
    setup, machine, results = out["setup"], out["machine"], out["results"]
    base = results["plain torch loop"]["train_seconds"]
    optimiser = (f"SGD lr {setup['lr']:g} momentum {setup['momentum']}"
                 if setup["optimizer"] == "sgd" else f"Adam lr {setup['lr']:g}")
    lines = [
        "# Avalanche on the EPIC treadmill experiment (generated by "
        "`benchmarks/strategies_avalanche/run.py`)",
        "",
        f"Hip angle in degrees from the 12 IMU channels; speeds 0.4 → 1.2 m/s as five "
        f"experiences; causal windows of {setup['window']} (padding: {setup['padding']}); the "
        f"first {setup['train_fraction']:.0%} of each speed for training, the rest for testing; "
        f"TCN 3 × 32 with one shared head; {optimiser}, batch {setup['batch']}, "
        f"{setup['epochs']} epochs per experience; "
        + ("a new optimiser per experience in the hand-written loops; "
           if setup.get("plain_fresh_optimizer") else "")
        + f"seed {setup['seed']}; {setup['torch_threads']} torch thread(s); "
        + ", ".join(f"{k} {v}" for k, v in machine.items())
        + ". R² over all test predictions of a task after the last experience.",
        "",
        "| strategy | mean R² | worst R² | 1st task own stage | 1st task last | train s "
        "| × plain | non-finite from experience |",
        "|" + "---|" * 8,
    ]
    for name, r in results.items():
        lines.append(
            f"| {name} | {r['mean_r2']:.3f} | {r['worst_r2']:.3f} | "
            f"{r['first_task_own_stage']:.3f} | {r['first_task_last']:.3f} | "
            f"{r['train_seconds']:.1f} | {r['train_seconds'] / base:.2f} | "
            f"{r['diverged_from_stage'] or '–'} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None,
                        help="folder for results.json and results.md (default: "
                        "benchmarks/strategies_avalanche/<optimizer>[_plain][_fresh]/seed<N>/)")
    parser.add_argument("--optimizer", choices=["sgd", "adam"], default="sgd",
                        help="SGD lr 1e-3 momentum 0.9 (the issue's) or Adam lr 1e-3 "
                        "(skprospective's default), for every run")
    parser.add_argument("--fresh-optimizer", action="store_true",
                        help="the hand-written loops make a new optimiser per experience "
                        "(as skprospective does) instead of keeping one (as Avalanche does)")
    parser.add_argument("--plain-only", action="store_true",
                        help="only the hand-written loops (no avalanche import)")
    parser.add_argument("--report-only", action="store_true",
                        help="rewrite results.md of --out from its results.json, no training")
    args = parser.parse_args(argv)
    if args.out is None:
        setting = (args.optimizer + ("_plain" if args.plain_only else "")
                   + ("_fresh" if args.fresh_optimizer else ""))
        args.out = HERE / setting / f"seed{args.seed}"
    if args.report_only:
        out = json.loads((args.out / "results.json").read_text())
        (args.out / "results.md").write_text(markdown(out))
        return
    torch.set_num_threads(1)
    tasks = load(args.data)
    opt = args.optimizer
    fresh = args.fresh_optimizer
    results = {"plain torch loop": summary(*plain_loop(tasks, args.seed, optimizer=opt,
                                                       fresh_optimizer=fresh)),
               "plain ER loop": summary(*plain_loop(tasks, args.seed, replay=True,
                                                    optimizer=opt, fresh_optimizer=fresh))}
    if not args.plain_only:
        results.update({k: summary(*v)
                        for k, v in avalanche_runs(tasks, args.seed, opt).items()})
    for name, r in results.items():
        if r["diverged_from_stage"]:
            print(f"  WARNING: {name} predicted non-finite values from experience "
                  f"{r['diverged_from_stage']} on (diverged; Avalanche raised no warning)")
    packages = {p: version(p) for p in ("torch", "pandas", "numpy")}
    if not args.plain_only:
        packages.update({p: version(p) for p in ("avalanche-lib", "torchvision", "quadprog")})
    out = {
        "setup": {"files": FILES, "inputs": IMU, "target": f"{TARGET} (degrees)",
                  "window": WINDOW, "padding": "left-edge, per split", "train_fraction":
                  TRAIN_FRACTION, "batch": BATCH, "epochs": EPOCHS, "lr": LR,
                  "optimizer": args.optimizer, "plain_fresh_optimizer": args.fresh_optimizer,
                  "momentum": MOMENTUM, "mem_size": MEM_SIZE, "gem_patterns_per_exp":
                  GEM_PER_EXP, "ewc_lambda": EWC_LAMBDA, "seed": args.seed,
                  "torch_threads": torch.get_num_threads()},
        "machine": {"python": platform.python_version(), **packages, "revision": revision()},
        "results": results,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(out, indent=2) + "\n")
    text = markdown(out)
    (args.out / "results.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
