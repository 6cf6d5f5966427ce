"""Accuracy at the defaults: every shared dataset, several seeds, against the per-task floor.

For each standard scenario (``skprospective.evaluation.BENCHMARKS``: the bundled OpenCap
activities; EPIC 5 and 10 speeds; CMU locomotion; Hamner running, one stream per subject)
the tasks are learned in a fixed order and every task's held-out end (30 %) is scored after
the last task. Models: the continual strategies none, replay, prospective, pnn, gem and
ewc in ``TaskIncrementalRegressor`` with a *variant* of the estimator parameters (``old``:
the defaults before the accuracy issue, ``new``: the code's current defaults, ``new1``
and ``new0``: the defaults before ``weight_decay=1e-3`` and before ``min_steps="auto"``,
or an ablation), beside a Ridge and a random forest trained separately per task on the same
causal windows and splits (``PerTaskRegressor``), and a joint multitask model (all tasks
at once: the upper reference). Cells run through ``skprospective.evaluation.run_grid``
(``--jobs``/``--scheduler``), one torch thread each.

Two kinds of variants fit another model: ``SplitSeedRegressor`` and its subclasses give
the initialisation and the training order seeds of their own and hold one at seed 0 (the
spread's cause), and two prototypes try what a start can do about it
(``ZeroOutputRegressor``, and the mean of three seeds, now ``SeedEnsembleRegressor``).

Every record goes to ``results.json`` beside this file (merged: a rerun replaces the cells it
recomputes) and the tables to ``results.md``.

Run: ``python benchmarks/accuracy/run.py --variants old,new --seeds 5 --jobs 2``
(``--datasets``, ``--models``, ``--data-dir``; ``--first-seed 3 --seeds 1`` runs seed 3
alone, so an hours-long cell can run seed by seed; ``--report-only`` rewrites results.md).
"""

import argparse
import json
import os
import platform
import sys
import time
from contextlib import nullcontext
from pathlib import Path

import joblib
import numpy as np
import pandas as pd
import torch
from scipy.stats import wilcoxon
from sklearn.base import clone
from sklearn.ensemble import RandomForestRegressor
from sklearn.linear_model import Ridge
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils import check_random_state
from tqdm.auto import tqdm

from skprospective import SeedEnsembleRegressor, TaskIncrementalRegressor
from skprospective._provenance import code_revision, environment
from skprospective.estimators import PerTaskRegressor
from skprospective.evaluation import BENCHMARKS, benchmark_streams, run_grid
from skprospective.metrics import nrmse, r2, rmse
from skprospective.rehearsal import TaskBalancedReservoir
from skprospective.strategies import STRATEGIES

HERE = Path(__file__).resolve().parent
DEFAULT_DATA = Path(os.environ.get("SKPROSPECTIVE_SHARED_DATASETS",
                                   HERE.parents[2] / "shared" / "datasets"))
CONTINUAL = ("none", "replay", "prospective", "pnn", "gem", "ewc")
CLASSIC = ("ridge", "forest")
MODELS = (*CONTINUAL, *CLASSIC, "joint")

#: The estimator defaults before the accuracy issue, spelled out so that they stay
#: reproducible after the defaults change.
OLD = {"window": 32, "max_epochs": 30, "patience": 10, "batch_size": 100,
       "optimizer": "adam", "lr": 1e-3, "validation_fraction": 0.2,
       "rehearsal_pool": "validation", "rehearsal_size": 3000, "min_steps": 0,
       "weight_decay": 0.0}
OLD_STRATEGIES = {"prospective": {"imagined_fraction": 0.5, "horizon": 1, "budget": "shared",
                                  "imagine_if": "always"}}

#: The defaults of 2026-12-23, before ``weight_decay=1e-3`` ("new1"), and of 2026-12-17,
#: before ``min_steps="auto"`` as well ("new0"; 2000 steps at the default 30 epochs).
NEW1 = {"weight_decay": 0.0}
NEW0 = {**NEW1, "min_steps": 0}

#: name -> (estimator parameters, strategy name -> strategy parameters). "new" is the
#: code's current defaults, "new1" and "new0" the earlier ones (above); the others are
#: the ablations behind each default change. Records of "new+min_steps2000" (the same
#: parameters as "new1") are kept under "new1", those of "new+wd1e-3" under "new".
VARIANTS = {
    "old": (OLD, OLD_STRATEGIES),
    "new": ({}, {}),
    "new1": (NEW1, {}),
    "new0": (NEW0, {}),
    "new1+pool_validation": ({**NEW1, "rehearsal_pool": "validation"}, {}),
    "new1+prospective_shared": (NEW1, {"prospective": {"budget": "shared"}}),
    "new1+prospective_always": (NEW1, {"prospective": {"imagine_if": "always"}}),
    # Imagine only from a g that beats persistence on the task's validation transitions.
    "new1+prospective_skilled": (NEW1, {"prospective": {"imagine_if": "skilled"}}),
    "new0+prospective_skilled": (NEW0, {"prospective": {"imagine_if": "skilled"}}),
    # The paper's two prospective settings, one at a time, at the cheaper min_steps=0.
    "new0+prospective_shared": (NEW0, {"prospective": {"budget": "shared"}}),
    "new0+prospective_always": (NEW0, {"prospective": {"imagine_if": "always"}}),
    # Training stability on short tasks (OpenCap's last task, drop jump, has 410 training
    # samples: 82 of them decide early stopping).
    "new0+patience30": ({**NEW0, "patience": 30}, {}),
    "new0+epochs60": ({**NEW0, "max_epochs": 60}, {}),
    # Window length against the sampling rate: 32 samples are 0.32 s at 100 Hz (EPIC,
    # OpenCap, Hamner) and 0.53 s at 60 fps (CMU). On CMU window 64 cannot run: its run
    # clip has 60 samples, fewer than 64 / 0.8 (the estimator says so and fails the cell).
    "new0+window16": ({**NEW0, "window": 16}, {}),
    "new0+window64": ({**NEW0, "window": 64}, {}),
    # Dropout (0 by default, for speed: benchmarks/backbones/results.md): does it steady
    # the short tasks?
    "new0+dropout0.1": ({**NEW0, "backbone_params": {"dropout": 0.1}}, {}),
    # Learning-rate schedule within each task's run (the default is a constant rate).
    "new0+cosine": ({**NEW0, "lr_schedule": "cosine"}, {}),
    "new0+plateau": ({**NEW0, "lr_schedule": "plateau"}, {}),
    # Initialisation apart from batch order (SplitSeedRegressor): both from random_state
    # by separate streams, or one of them held at seed 0 while random_state moves the other.
    "new0+seeds_split": (NEW0, {}),
    "new0+init_fixed": (NEW0, {}),
    "new0+backbone_fixed": (NEW0, {}),
    "new0+heads_fixed": (NEW0, {}),
    "new0+order_fixed": (NEW0, {}),
    "new1+init_fixed": (NEW1, {}),
    # A new task's head starts as a copy of the last one instead of at random.
    "new0+head_previous": ({**NEW0, "head_init": "previous"}, {}),
    "new0+head_zero_output": (NEW0, {}),
    # The mean of three models from three seeds (SeedEnsembleRegressor; its prototype,
    # the same members, ran the records up to 95b9a81), at min_steps=0 and at the defaults.
    "new0+ensemble3": (NEW0, {}),
    "new1+ensemble3": (NEW1, {}),
    # The L2 penalty (weight_decay; 1e-3 is the default since 2026-12-24): does it make
    # the last task's R² depend less on the initialisation?
    "new+wd1e-4": ({"weight_decay": 1e-4}, {}),
    "new+wd3e-3": ({"weight_decay": 3e-3}, {}),
    "new+wd1e-2": ({"weight_decay": 1e-2}, {}),
    "old+pool_all": ({**OLD, "rehearsal_pool": "all"}, OLD_STRATEGIES),
    "old+window16": ({**OLD, "window": 16}, OLD_STRATEGIES),
    "old+window64": ({**OLD, "window": 64}, OLD_STRATEGIES),
    "old+patience30": ({**OLD, "patience": 30}, OLD_STRATEGIES),
    "old+epochs60": ({**OLD, "max_epochs": 60}, OLD_STRATEGIES),
    "old+min_steps1000": ({**OLD, "min_steps": 1000}, OLD_STRATEGIES),
    "old+min_steps3000": ({**OLD, "min_steps": 3000}, OLD_STRATEGIES),
    "old+pool_all+min_steps1000": ({**OLD, "rehearsal_pool": "all", "min_steps": 1000},
                                   OLD_STRATEGIES),
}


#: Set by --max-epochs for a quick check of the script (recorded with the run).
OVERRIDES = {}


class SplitSeedRegressor(TaskIncrementalRegressor):
    """``TaskIncrementalRegressor`` whose weight initialisation and training randomness
    come from separate seeds, so that one can be held while ``random_state`` moves the
    other (the estimator itself draws both from one stream).

    *Initialisation* is the backbone's initial weights (``"backbone"``) and every task
    head's (and PNN column's, ``"heads"``); *order* is everything else: batch order,
    reservoir sampling and the strategies' generators. ``fixed`` (a class attribute, so
    that ``clone`` keeps it) names the parts drawn from seed 0 whatever ``random_state``
    is (``"init"`` is backbone and heads); the others come from ``random_state``.
    """

    fixed = ()

    def _base_seed(self, part, offset):
        state = 0 if part in self.fixed else self.random_state
        return int(check_random_state(state).randint(np.iinfo(np.int32).max) + offset)

    def _seed(self):  # order: one seed per training run, as in the estimator
        return self._base_seed("order", 7919 * len(getattr(self, "history_", [])))

    def _init_seed(self, n_tasks):
        return self._base_seed("backbone" if n_tasks == 0 else "heads",
                               15485863 + 7919 * n_tasks)

    def _initialize(self, X_train, y_train, seed, scaling=None):
        with torch.random.fork_rng(devices=[]):  # the order stream is left as it was
            super()._initialize(X_train, y_train, self._init_seed(0), scaling)
        if self.buffer_ is not None:  # reservoir sampling is order, not initialisation
            self.buffer_ = TaskBalancedReservoir(self.rehearsal_size,
                                                 np.random.default_rng(seed))

    def _task_index(self, label):
        if label in self.tasks_:
            return super()._task_index(label)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self._init_seed(len(self.tasks_) + 1))
            return super()._task_index(label)


class InitFixedRegressor(SplitSeedRegressor):
    fixed = ("backbone", "heads")


class BackboneFixedRegressor(SplitSeedRegressor):
    fixed = ("backbone",)


class HeadsFixedRegressor(SplitSeedRegressor):
    fixed = ("heads",)


class OrderFixedRegressor(SplitSeedRegressor):
    fixed = ("order",)


class ZeroOutputRegressor(TaskIncrementalRegressor):
    """A prototype: every new head's output layer starts at zero (the head predicts
    the standardised mean, and only its hidden layer is random), to see whether a
    quieter start narrows the initialisation's spread."""

    def _task_index(self, label):
        new = label not in self.tasks_
        index = super()._task_index(label)
        if new:
            with torch.no_grad():
                for parameter in self.module_.heads[-1].net[-1].parameters():
                    parameter.zero_()
        return index


#: Variants fitted by another class than TaskIncrementalRegressor.
VARIANT_CLASSES = {"new0+seeds_split": SplitSeedRegressor,
                   "new0+init_fixed": InitFixedRegressor,
                   "new0+backbone_fixed": BackboneFixedRegressor,
                   "new0+heads_fixed": HeadsFixedRegressor,
                   "new0+order_fixed": OrderFixedRegressor,
                   "new1+init_fixed": InitFixedRegressor,
                   "new0+head_zero_output": ZeroOutputRegressor}

#: Variants whose model is a SeedEnsembleRegressor of this many members.
ENSEMBLES = {"new0+ensemble3": 3, "new1+ensemble3": 3}


def continual_model(name, variant):
    params, strategy_params = VARIANTS[variant]
    strategy = STRATEGIES[name](**strategy_params.get(name, {}))
    estimator = VARIANT_CLASSES.get(variant, TaskIncrementalRegressor)
    # Scored with the true task: no mode recogniser (its own random stream, so the
    # regression is the same with or without it; it only costs training time).
    model = estimator(strategy=strategy, **{"recognizer": None, **params, **OVERRIDES})
    if variant in ENSEMBLES:
        return SeedEnsembleRegressor(model, n_members=ENSEMBLES[variant])
    return model


def window_of(variant):
    params = VARIANTS[variant][0]
    return params.get("window", TaskIncrementalRegressor().window)


def classic_model(name, window):
    base = (make_pipeline(StandardScaler(), Ridge(alpha=1.0)) if name == "ridge" else
            RandomForestRegressor(n_estimators=100, max_features="sqrt", n_jobs=1))
    return PerTaskRegressor(base, window=window)


def _final_rows(frame):
    """Scores after the last stage, one row per (cell, task)."""
    last = frame.groupby(["estimator", "stream", "seed"])["stage"].transform("max")
    final = frame[(frame["stage"] == last) & frame["status"].eq("ok")]
    wide = final.pivot_table(index=["estimator", "stream", "seed", "task"], columns="metric",
                             values="value").reset_index()
    per_stage = frame.groupby(["estimator", "stream", "seed", "stage"])["fit_seconds"].first()
    seconds = per_stage.groupby(["estimator", "stream", "seed"]).sum().rename(
        "train_seconds").reset_index()
    return wide.merge(seconds, on=["estimator", "stream", "seed"])


def _joint_cell(estimator, stream, seed):
    """Fit all tasks at once (multitask learning), score each task's test part."""
    est = clone(estimator).set_params(random_state=seed)
    X = np.concatenate([v[0] for v in stream.values()])
    y = np.concatenate([v[1] for v in stream.values()])
    task = np.concatenate([np.full(len(v[0]), k, dtype=object) for k, v in stream.items()])
    seq = np.concatenate([v[4] for v in stream.values()])
    start = time.perf_counter()
    est.fit(X, y, task=task, sequence=seq)
    seconds = time.perf_counter() - start
    rows = []
    for label, (_, _, X_te, y_te, _, s_te) in stream.items():
        pred = est.predict(X_te, task=label, sequence=s_te)
        rows.append({"task": label, "r2": r2(y_te, pred), "rmse": rmse(y_te, pred),
                     "nrmse": nrmse(y_te, pred), "train_seconds": seconds, "seed": seed})
    return rows


def run(datasets, variants, models, seeds, data_dir, jobs, save):
    """Every requested cell; ``save(records)`` after each (model, variant) so a long run
    can be read (and resumed) while it goes."""
    records = []
    for dataset in datasets:
        streams = benchmark_streams(dataset, data_dir)
        grid = {}
        for variant in variants:
            for name in CONTINUAL:
                if name in models:
                    grid[(variant, name)] = continual_model(name, variant)
        for window in sorted({window_of(v) for v in variants}):
            for name in CLASSIC:
                if name in models:
                    grid[(f"classic-w{window}", name)] = classic_model(name, window)
        print(f"{dataset}: {len(grid)} models x {len(streams)} stream(s) x {len(seeds)} seeds",
              flush=True)
        for (variant, model), estimator in grid.items():
            print(f"  {variant} {model}:", flush=True)
            frame = run_grid({model: estimator}, streams, seeds=seeds, n_jobs=jobs)
            for _, row in frame[frame["status"] == "failed"].iterrows():
                print(f"  FAILED {variant} {model} {row['stream']} seed {row['seed']}: "
                      f"{row['error']}", flush=True)
            final = _final_rows(frame)
            new = [{"dataset": dataset, "variant": variant, "model": model,
                    "stream": row["stream"], "seed": int(row["seed"]), "task": row["task"],
                    "r2": row["r2"], "rmse": row["rmse"], "nrmse": row["nrmse"],
                    "train_seconds": row["train_seconds"]} for _, row in final.iterrows()]
            records += new
            save(new)
            mean = np.mean([r["r2"] for r in new]) if new else float("nan")
            print(f"  {variant} {model}: mean R² {mean:.3f} "
                  f"({frame.attrs['cell_seconds'] and max(frame.attrs['cell_seconds'].values()):.0f} s "
                  "slowest cell)", flush=True)
        if "joint" in models:
            cells = [(v, s, seed) for v in variants for s in streams for seed in seeds]
            out = joblib.Parallel(n_jobs=jobs, return_as="generator")(
                joblib.delayed(_joint_cell)(continual_model("replay", v), streams[s], seed)
                for v, s, seed in cells)
            new = []
            for (variant, stream, _), rows in tqdm(zip(cells, out), total=len(cells),
                                                   desc=f"{dataset} joint"):
                for row in rows:
                    new.append({"dataset": dataset, "variant": variant, "model": "joint",
                                "stream": stream, **row})
            records += new
            save(new)
    return records


def merge(old, new):
    def key(r):
        return (r["dataset"], r["variant"], r["model"], r["stream"], r["seed"], r["task"])
    merged = {key(r): r for r in old}
    merged.update({key(r): r for r in new})
    return list(merged.values())


def summarise(records):
    """Per dataset, variant and model: the numbers of the issue's targets."""
    frame = pd.DataFrame(records)
    rows = []
    for (dataset, variant, model), part in frame.groupby(["dataset", "variant", "model"]):
        tasks = list(BENCHMARKS[dataset].tasks)
        # Mean over tasks (and subjects) per seed, then mean and sd over seeds.
        per_seed = part.groupby("seed")["r2"].mean()
        is_last = part["task"] == tasks[-1]
        last = part[is_last].groupby("seed")["r2"].mean()
        earlier = part[~is_last].groupby("seed")["r2"].mean()
        worst = part.groupby("task")["r2"].mean().min()
        time_per_stream = part.groupby(["seed", "stream"])["train_seconds"].first()
        rows.append({"dataset": dataset, "variant": variant, "model": model,
                     "seeds": int(per_seed.size), "mean_r2": per_seed.mean(),
                     "sd_r2": per_seed.std(ddof=1) if per_seed.size > 1 else np.nan,
                     "last_r2": last.mean(),
                     "sd_last_r2": last.std(ddof=1) if last.size > 1 else np.nan,
                     "sd_r2_without_last": (earlier.std(ddof=1) if earlier.size > 1
                                            else np.nan),
                     "worst_task_r2": worst,
                     "train_s_per_stream": time_per_stream.median()})
    return pd.DataFrame(rows)


def paired(records, dataset, variant, a="prospective", b="replay"):
    """Wilcoxon of a - b on the per-seed (and per-subject) mean R²."""
    frame = pd.DataFrame(records)
    part = frame[(frame["dataset"] == dataset) & (frame["variant"] == variant)]
    means = part.groupby(["model", "stream", "seed"])["r2"].mean()
    if a not in means.index.get_level_values(0) or b not in means.index.get_level_values(0):
        return None
    da, db = means.loc[a], means.loc[b]
    common = da.index.intersection(db.index)
    diff = (da.loc[common] - db.loc[common]).to_numpy()
    if len(diff) < 2 or np.all(diff == 0):
        return {"n": int(len(diff)), "mean_diff": float(np.mean(diff)) if len(diff) else np.nan,
                "p": np.nan}
    return {"n": int(len(diff)), "mean_diff": float(diff.mean()),
            "p": float(wilcoxon(diff).pvalue)}


#: The issue's targets at the defaults: gap to the per-task forest, sd over seeds of the
#: mean R² and of the last task's R², and prospective − replay (paired over seeds).
MIN_GAP, MAX_SD, MAX_SD_LAST, MAX_LOSS_TO_REPLAY = -0.01, 0.02, 0.03, -0.005


def _mark(text, ok):
    """``text``, with ✗ when a target was missed (``ok`` False; None: no target)."""
    return text if ok is None or ok else f"{text} ✗"


def targets(table, records, variant="new", baseline="new0", fallback="new1"):
    """One row per dataset: each target at ``variant`` (✗ where missed, – where not run);
    a model not run at ``variant`` shows its ``fallback`` row, named in the model cell."""
    lines = [f"## Targets at the current defaults (`{variant}`)", "",
             f"✗ marks a missed target: gap to the forest ≥ {MIN_GAP}, sd of the mean R² ≤ "
             f"{MAX_SD}, sd of the last task's R² ≤ {MAX_SD_LAST}, prospective − replay ≥ "
             f"{MAX_LOSS_TO_REPLAY}; – not run. **sd w/o last** is the sd over seeds of the "
             "mean over every task but the last (how much of the spread one task makes). "
             f"**train s** is the model's median training seconds per stream at `{variant}`, "
             f"beside (in brackets) replay's at `{baseline}`: separate runs, under different "
             "loads of the machine, so the ratio is rough. The forest row is the floor "
             "itself: its spread over its own `random_state` is the test parts' noise. A "
             f"model named with `({fallback})` was not run at `{variant}`: its row is the "
             f"earlier defaults' (`{fallback}`).", "",
             "| dataset | model | gap | sd mean | sd w/o last | sd last | prosp − replay (p) "
             "| train s |", "|---|---|---|---|---|---|---|---|"]
    forest_variant = f"classic-w{window_of(variant)}"
    for dataset in BENCHMARKS:
        part = table[table["dataset"] == dataset].set_index(["variant", "model"])
        if (forest_variant, "forest") not in part.index:
            continue
        forest_mean = part.loc[(forest_variant, "forest"), "mean_r2"]
        test = paired(records, dataset, variant)
        for model in ("forest", "replay", "prospective", "pnn", "gem", "joint"):
            key = (forest_variant if model == "forest" else variant, model)
            label = model
            if key not in part.index and (fallback, model) in part.index:
                key, label = (fallback, model), f"{model} ({fallback})"
            if key not in part.index:
                lines.append(f"| {dataset} | {model} | – | – | – | – | – | – |")
                continue
            r = part.loc[key]
            gap = r["mean_r2"] - forest_mean
            versus = "–"
            # The pairing is at ``variant``: a fallback row has none to show.
            if (model == "prospective" and key[0] == variant and test
                    and np.isfinite(test["mean_diff"])):
                versus = _mark(f"{test['mean_diff']:+.3f}",
                               test["mean_diff"] >= MAX_LOSS_TO_REPLAY) + f" ({test['p']:.2g})"
            seconds = f"{r['train_s_per_stream']:.0f}"
            if model == "replay" and (baseline, "replay") in part.index:
                seconds += f" ({part.loc[(baseline, 'replay'), 'train_s_per_stream']:.0f})"
            rehearses = model in ("replay", "prospective")
            cells = [_mark(f"{gap:+.3f}", gap >= MIN_GAP if rehearses else None),
                     _mark(f"{r['sd_r2']:.3f}", r["sd_r2"] <= MAX_SD),
                     f"{r['sd_r2_without_last']:.3f}",
                     _mark(f"{r['sd_last_r2']:.3f}", r["sd_last_r2"] <= MAX_SD_LAST),
                     versus, seconds]
            lines.append(f"| {dataset} | {label} | " + " | ".join(cells) + " |")
    return lines + [""]


def _seed_text(run):
    """``5 seeds`` for a run of seeds 0..4, else the seeds it ran (``seeds 2-3``)."""
    first, n = run.get("first_seed", 0), run["seeds"]
    if n == 1:
        return f"seed {first}"
    return f"{n} seeds" if first == 0 else f"seeds {first}-{first + n - 1}"


def runs_with_records(results):
    """The runs some record still comes from, in order. A record is claimed by the latest
    run (the one started last) of its revision that covered its dataset, variant and
    seed, since a later run's records replace an earlier one's; a run that claims none
    describes nothing in the tables (``results.json`` keeps its entry)."""
    kept = {(r["revision"], r["dataset"], r["variant"], r["seed"]) for r in results["records"]}
    claimed, described = set(), []
    for run in reversed(results["runs"]):
        first = run.get("first_seed", 0)
        keys = {(run["revision"], dataset, variant, seed)
                for dataset in run["datasets"].split(",")
                for variant in run["variants"].split(",")
                for seed in range(first, first + run["seeds"])} & kept
        if keys - claimed:
            described.append(run)
        claimed |= keys
    return described[::-1]


def render(results):
    records = results["records"]
    table = summarise(records)
    lines = ["# Accuracy at the defaults: results", "",
             "Generated by `python benchmarks/accuracy/run.py` (see its docstring). Runs "
             "recorded (those some record in the tables comes from): " + "; ".join(f"{r['variants']} on {r['datasets']} at code "
                                     f"{r['revision']} ({r['date']}, {_seed_text(r)}"
                                     + ("" if r.get("complete", True) else
                                        ", stopped before its end") + ")"
                                     for r in runs_with_records(results)) + ".", "",
             "Per-task R² on each task's held-out last 30 % after the last task; **mean** is "
             "over tasks (and subjects), then mean ± sd over seeds; **last** is the last "
             "task's R² (nothing to forget: training stability alone); **worst** the lowest "
             "task mean; **gap** = mean − the per-task random forest's mean (target ≥ −0.01); "
             "time = median training seconds per task stream (contended machine: compare "
             "within a run only). Variants are parameter sets (`VARIANTS` in `run.py`): "
             "**new** the current defaults (`weight_decay=1e-3`, and `min_steps=\"auto\"`: "
             "at least 2000 optimiser steps per task at the default 30 epochs), **new1** "
             "the defaults before the weight decay (`weight_decay=0`), **new0** those "
             "before `min_steps=\"auto\"` as well (`min_steps=0`), **old** the defaults "
             "before the accuracy issue; a record is filed under the variant whose "
             "parameters it ran with, whatever the defaults were at its code revision (the "
             "runs of `new+min_steps2000` are `new1`, those of `new+wd1e-3` `new`).", ""]
    lines += targets(table, records)
    for dataset in BENCHMARKS:
        part = table[table["dataset"] == dataset]
        if part.empty:
            continue
        lines += [f"## {BENCHMARKS[dataset].title}", "",
                  "| variant | model | seeds | mean R² | last-task R² | worst task | gap to "
                  "forest | train s |", "|---|---|---|---|---|---|---|---|"]
        forest = part[part["model"] == "forest"]
        forest_mean = forest["mean_r2"].iloc[0] if len(forest) else np.nan
        order = {m: i for i, m in enumerate(MODELS)}
        part = part.assign(o=part["model"].map(order)).sort_values(["variant", "o"])
        for _, r in part.iterrows():
            lines.append(
                f"| {r['variant']} | {r['model']} | {r['seeds']} | {r['mean_r2']:.3f} ± "
                f"{r['sd_r2']:.3f} | {r['last_r2']:.3f} ± {r['sd_last_r2']:.3f} | "
                f"{r['worst_task_r2']:.3f} | {r['mean_r2'] - forest_mean:+.3f} | "
                f"{r['train_s_per_stream']:.0f} |")
        tests = []
        for variant in sorted(part["variant"].unique()):
            if variant.startswith("classic"):
                continue
            result = paired(records, dataset, variant)
            if result:
                tests.append(f"{variant}: prospective − replay {result['mean_diff']:+.4f} "
                             f"(n = {result['n']}, Wilcoxon p = {result['p']:.3g})")
        if tests:
            lines += ["", "Paired over seeds (and subjects): " + "; ".join(tests) + "."]
        lines.append("")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--datasets", default=",".join(BENCHMARKS),
                        help="comma-separated scenarios (default: all available)")
    parser.add_argument("--variants", default="new",
                        help=f"comma-separated parameter variants, of {sorted(VARIANTS)}")
    parser.add_argument("--models", default=",".join(MODELS),
                        help=f"comma-separated models, of {list(MODELS)}")
    parser.add_argument("--seeds", type=int, default=5,
                        help="how many seeds, from --first-seed (default 5)")
    parser.add_argument("--first-seed", type=int, default=0,
                        help="the first seed (default 0): a long run split into one run per "
                             "seed keeps each seed's records as soon as it ends")
    parser.add_argument("--jobs", type=int, default=None, help="parallel cells (default 1)")
    parser.add_argument("--scheduler", default=None,
                        help="address of a running Dask scheduler to run the cells on")
    parser.add_argument("--data-dir", type=Path, default=DEFAULT_DATA,
                        help="folder holding the shared datasets")
    parser.add_argument("--out", type=Path, default=HERE, help="folder for the results")
    parser.add_argument("--max-epochs", type=int, default=None,
                        help="override every continual model's max_epochs (a quick check "
                             "of the script, not a result)")
    parser.add_argument("--report-only", action="store_true",
                        help="rewrite results.md from results.json")
    args = parser.parse_args(argv)
    path = args.out / "results.json"
    results = json.loads(path.read_text()) if path.exists() else {"runs": [], "records": []}
    if args.max_epochs is not None:
        OVERRIDES["max_epochs"] = args.max_epochs
    if not args.report_only:
        variants = args.variants.split(",")
        unknown = [v for v in variants if v not in VARIANTS]
        if unknown:
            parser.error(f"unknown variant(s) {unknown}")
        datasets = [d for d in args.datasets.split(",")
                    if BENCHMARKS[d].folder is None or (args.data_dir / BENCHMARKS[d].folder).is_dir()]
        start = time.perf_counter()
        if args.scheduler:
            from distributed import Client

            client = Client(args.scheduler)
            backend = joblib.parallel_backend("dask")
        else:
            client, backend = None, nullcontext()
        args.out.mkdir(parents=True, exist_ok=True)
        revision = code_revision()

        # The run's entry is written with the first records and kept up to date, so a
        # stopped run still says what it was (``complete`` stays false).
        entry = {"revision": revision, "date": time.strftime("%Y-%m-%d %H:%M"),
                 "datasets": ",".join(datasets), "variants": ",".join(variants),
                 "models": args.models, "seeds": args.seeds, "first_seed": args.first_seed,
                 "jobs": args.jobs,
                 "overrides": dict(OVERRIDES), "wall_seconds": 0.0,
                 "machine": f"{os.cpu_count()} cores, {platform.machine()}",
                 "environment": environment(),
                 "complete": False}
        results["runs"].append(entry)

        def save(new):
            for record in new:
                record["revision"] = revision
            results["records"] = merge(results["records"], new)
            entry["wall_seconds"] = time.perf_counter() - start
            path.write_text(json.dumps(results, indent=1) + "\n")

        with backend:
            run(datasets, variants, args.models.split(","),
                list(range(args.first_seed, args.first_seed + args.seeds)),
                args.data_dir, args.jobs, save)
        if client is not None:
            client.close()
        entry.update(wall_seconds=time.perf_counter() - start, complete=True)
        path.write_text(json.dumps(results, indent=1) + "\n")
    text = render(results)
    (args.out / "results.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
