"""Mode recogniser: solvers and forms of the summary classifier, fitted on the same windows.

The summary recogniser (``recognizer="summary"``) is a linear classifier of per-channel
window statistics. For each standard scenario and seed a
``TaskIncrementalRegressor`` (replay) learns the tasks in order; the windows it hands its
recogniser after the last task (that task's windows and the replay samples of the
earlier ones) are recorded, and every candidate of :data:`SOLVERS` is fitted on exactly
those windows: shrinkage LDA (``recognizer_classifier="lda"``, the default: Ledoit-Wolf
shrinkage, equal priors) on the whole window, on sub-windows and on shorter spans; the
network loop's Adam on the logistic loss (lr 1e-3, batch 256, at most 60 epochs,
patience 5; the default until 20cbafa); the logistic regression solved by lbfgs
(``recognizer_classifier="logistic"``, the default before LDA) on the whole window at
``C=1`` and ``C=0.1``, and on sub-windows of 8, 12, 16 and 24 samples
(``recognizer_window``: fitted on the newest L samples of each window, logits averaged
over the window's sub-windows; 16, half the window, is ``"auto"``), some at
``C=0.1`` and ``0.01``, some averaged over the newest 16 to 24 samples only (a shorter
span, ``recognizer_span``). Classes count equally throughout (LDA's priors, the
logistic loss's inverse-frequency weights). Each is scored as ``benchmarks/task_free`` scores the estimator: the held-out end of every task
stitched twice into one stream, balanced accuracy on steady-state windows (more than
0.3 s after a true change), and decisions over time (probability >= 0.8 for 0.1 s):
accuracy, mean switch delay, false switches per minute of the stream and, of them, those
in steady locomotion per minute of it (the target's measure: a wrong mode on the way to
the new one, just after a true change, is a transition error). The candidates of
:data:`SHORTLIST` are also decided at every threshold and dwell of :data:`DECISIONS`.

The regression is trained with ``max_epochs=1, min_steps=0``: the summary recogniser
reads the scaled windows, not the network, and what it is handed (the windows, the
replay buffer) does not depend on the regression's budget (the script checks this on the first cell against
``max_epochs=2``).

Run: ``python benchmarks/recognizer_training/run.py [--seeds 5] [--datasets
opencap,cmu,epic5,hamner] [--data-dir ../shared/datasets]``. Writes ``results.json`` and
``results.md``. One process, one torch thread.
"""

import argparse
import json
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from sklearn.metrics import balanced_accuracy_score
from torch import nn
from tqdm.auto import tqdm

import skprospective.estimators._base as estimator_base
from skprospective import TaskIncrementalRegressor
from skprospective._provenance import code_revision
from skprospective.deploy import decide_modes
from skprospective.estimators._engine import train_module
from skprospective.estimators._recognizer import (
    class_weights,
    fit_lda,
    fit_logistic,
    new_recognizer,
)
from skprospective.evaluation import (
    BENCHMARKS,
    benchmark_streams,
    mode_metrics,
    steady_state_mask,
    stitch_stream,
)

HERE = Path(__file__).resolve().parent
DEFAULT_DATA = Path(os.environ.get("SKPROSPECTIVE_SHARED_DATASETS",
                                   HERE.parents[2] / "shared" / "datasets"))
THRESHOLD, DWELL, STEADY = 0.8, 0.1, 0.3
#: Other decision settings (threshold, dwell s) scored on the same probabilities, for the
#: candidates of :data:`SHORTLIST`.
DECISIONS = [(t, d) for t in (0.5, 0.6, 0.7, 0.8) for d in (0.05, 0.1, 0.2)]
#: Candidate -> (solver, recognizer_window L or None, lbfgs' C, span): the logits are
#: averaged over the sub-windows inside the newest ``span`` samples of each window (32:
#: the whole window, the default; shorter: ``recognizer_span``).
SOLVERS = {
    "LDA, whole window (the default)": ("lda", None, None, 32),
    "LDA, sub-windows of 8": ("lda", 8, None, 32),
    "LDA, sub-windows of 16 (\"auto\": half the window)": ("lda", 16, None, 32),
    "LDA, sub-windows of 8 over the newest 16 samples": ("lda", 8, None, 16),
    "LDA, one summary of the newest 16 samples": ("lda", 16, None, 16),
    "adam (60 epochs, whole window; the default before 20cbafa)": ("adam", None, 1.0, 32),
    "lbfgs, whole window (logistic, the default before LDA)": ("lbfgs", None, 1.0, 32),
    "lbfgs, whole window, C=0.1": ("lbfgs", None, 0.1, 32),
    "lbfgs, sub-windows of 8": ("lbfgs", 8, 1.0, 32),
    "lbfgs, sub-windows of 12": ("lbfgs", 12, 1.0, 32),
    "lbfgs, sub-windows of 16 (\"auto\": half the window)": ("lbfgs", 16, 1.0, 32),
    "lbfgs, sub-windows of 24": ("lbfgs", 24, 1.0, 32),
    "lbfgs, sub-windows of 8, C=0.1": ("lbfgs", 8, 0.1, 32),
    "lbfgs, sub-windows of 12, C=0.1": ("lbfgs", 12, 0.1, 32),
    "lbfgs, sub-windows of 12, C=0.01": ("lbfgs", 12, 0.01, 32),
    "lbfgs, sub-windows of 16 over the newest 24 samples": ("lbfgs", 16, 1.0, 24),
    "lbfgs, sub-windows of 16 over the newest 20 samples": ("lbfgs", 16, 1.0, 20),
    "lbfgs, sub-windows of 8 over the newest 16 samples": ("lbfgs", 8, 1.0, 16),
    "lbfgs, one summary of the newest 16 samples": ("lbfgs", 16, 1.0, 16),
}
#: What every other candidate is compared with, cell by cell.
DEFAULT = "LDA, whole window (the default)"
#: Candidates whose decisions are also scored at every setting of :data:`DECISIONS`.
SHORTLIST = [DEFAULT, "LDA, sub-windows of 8 over the newest 16 samples",
             "lbfgs, whole window (logistic, the default before LDA)",
             "lbfgs, sub-windows of 12, C=0.01",
             "lbfgs, sub-windows of 8 over the newest 16 samples"]


class RecordHandover:
    """Keeps the (windows, labels) the estimator hands ``fit_recognizer`` last."""

    def __enter__(self):
        self.original = estimator_base.fit_recognizer

        def record(estimator, windows, labels, seed):
            self.windows, self.labels = windows.clone(), labels.clone()
            return self.original(estimator, windows, labels, seed)

        estimator_base.fit_recognizer = record
        return self

    def __exit__(self, *exc):
        estimator_base.fit_recognizer = self.original


def fit_estimator(stream, seed, max_epochs):
    estimator = TaskIncrementalRegressor(max_epochs=max_epochs, min_steps=0,
                                         random_state=seed)
    with RecordHandover() as handed:
        for label, (X_tr, y_tr, _, _, s_tr, _) in stream.items():
            estimator.partial_fit(X_tr, y_tr, task=label, sequence=s_tr)
    return estimator, handed


def solve(estimator, windows, labels, candidate, seed):
    """A summary recogniser fitted on ``windows`` as ``candidate`` says (a key of
    :data:`SOLVERS`; class weights and ``recognizer_clip`` as the estimator's: results
    recorded before that parameter existed ran without a limit)."""
    solver, length, C, span = SOLVERS[candidate]
    n_tasks = len(estimator.tasks_)
    weight = class_weights(labels, n_tasks)
    torch.manual_seed(seed)
    module = new_recognizer(estimator, "summary", n_tasks, length=length,
                            span=span if span < estimator.window else None,
                            clip=estimator.recognizer_clip)
    inputs = module.fit_scaling(windows)
    if solver == "lda":
        fit_lda(module.out, inputs.double().numpy(), labels.numpy())
    elif solver == "lbfgs":
        fit_logistic(module.out, inputs.double().numpy(), labels.numpy(),
                     weight.double().numpy(), C=C)
    else:
        train_module(module.out, {"input": inputs}, labels, optimizer="adam", lr=1e-3,
                     batch_size=256, max_epochs=60, patience=5,
                     criterion=nn.CrossEntropyLoss, criterion_params={"weight": weight})
    return module.eval()


def score(estimator, module, stream, rate, decisions=()):
    """Per-window and switched scores of ``module`` as the estimator's recogniser; with
    ``decisions`` ((threshold, dwell) pairs) also the switched scores of each."""
    X, _, task = stitch_stream(stream, repeats=2)
    own, estimator.recognizer_ = estimator.recognizer_, module
    try:
        proba = estimator.predict_task_proba(X)
    finally:
        estimator.recognizer_ = own
    labels = list(estimator.tasks_)
    per_window = np.array(labels, dtype=object)[proba.argmax(axis=1)]
    steady = steady_state_mask(task, rate, after=STEADY)

    def switched(threshold, dwell):
        decided = decide_modes(proba, labels, rate, threshold=threshold, dwell=dwell)
        m = mode_metrics(task, decided, rate, labels=labels, steady_after=STEADY)
        return {"switched_accuracy": m["balanced_accuracy"], "delay": m["mean_switch_delay"],
                "false_per_min": m["false_switches_per_minute"],
                "steady_false_per_min": m["steady_false_switches_per_minute"],
                # Segments (a true mode, start to change) never decided as their mode.
                "missed_share": m["missed_changes"] / len(m["switch_delays"])}

    return {"steady_accuracy": balanced_accuracy_score(task[steady].astype(str),
                                                       per_window[steady].astype(str)),
            **switched(THRESHOLD, DWELL),
            "decisions": [{"threshold": t, "dwell": d, **switched(t, d)}
                          for t, d in decisions]}


def check_handover_is_budget_free(stream, seed):
    """The recogniser's training windows at max_epochs=1 equal those at max_epochs=2."""
    (_, a), (_, b) = fit_estimator(stream, seed, 1), fit_estimator(stream, seed, 2)
    if not (torch.equal(a.windows, b.windows) and torch.equal(a.labels, b.labels)):
        raise RuntimeError("the recogniser's windows depend on the regression's budget; "
                           "this benchmark's shortcut does not hold")


METRICS = [("steady_accuracy", "steady-state accuracy (per window)"),
           ("switched_accuracy", "accuracy (switched)"), ("delay", "switch delay s"),
           ("false_per_min", "false switches / min"),
           ("steady_false_per_min", "of them in steady locomotion, per min of it"),
           ("solve_seconds", "solver seconds")]


def render(results):
    from scipy.stats import wilcoxon

    frame = pd.DataFrame(results["records"])
    meta = results["meta"]
    lines = ["# Mode recogniser: solvers and forms, on the same windows", "",
             f"Generated by `python benchmarks/recognizer_training/run.py` (see its "
             f"docstring) at code {meta['revision']}, {meta['date']}, {meta['seeds']} seeds, "
             f"{meta['seconds'] / 60:.0f} min, one process and one torch thread. Every "
             "candidate fits the summary classifier on the same windows (those the estimator "
             "hands its recogniser after the last task); decisions over time: probability "
             f">= {THRESHOLD} for {DWELL} s; steady state: more than {STEADY} s after a true "
             "change. Mean ± sd over seeds of the mean over the dataset's streams (Hamner: "
             "7 subjects). Δ: steady-state accuracy minus that "
             "(seed and stream) of the default, the whole-window LDA: mean, cells where it is "
             "higher, and the Wilcoxon signed-rank p over cells.", "",
             "| dataset | candidate | " + " | ".join(t for _, t in METRICS) + " | Δ steady, "
             "higher in, p |", "|---|---|" + "---|" * (len(METRICS) + 1)]
    for dataset in dict.fromkeys(frame["dataset"]):
        part = frame[frame["dataset"] == dataset]
        present = [c for c, _ in METRICS if c in part]  # older records: fewer metrics
        per_seed = part.groupby(["solver", "seed"])[present].mean()
        cells = part.set_index(["solver", "stream", "seed"])["steady_accuracy"]
        for solver in SOLVERS:
            if solver not in per_seed.index.get_level_values(0):
                continue
            values = per_seed.loc[solver]
            row = [f"{values[c].mean():.3f} ± {values[c].std(ddof=1):.3f}"
                   if c in present else "–" for c, _ in METRICS]
            delta = ""
            if solver != DEFAULT:
                diff = (cells.loc[solver] - cells.loc[DEFAULT]).dropna()
                p = wilcoxon(diff).pvalue if len(diff) >= 5 and diff.abs().sum() else np.nan
                delta = (f"{diff.mean():+.3f}, {int((diff > 0).sum())} of {len(diff)}, "
                         f"p {p:.2g}")
            lines.append(f"| {dataset} | {solver} | " + " | ".join(row) + f" | {delta} |")
    lines += decision_table(frame)
    return "\n".join(lines) + "\n"


def decision_table(frame):
    """Delay and false switches of the :data:`SHORTLIST` at each decision setting."""
    rows = [{"dataset": r["dataset"], "solver": r["solver"], "seed": r["seed"], **d}
            for r in frame.to_dict(orient="records") for d in r.get("decisions") or []]
    if not rows:
        return []
    table = pd.DataFrame(rows)
    datasets = list(dict.fromkeys(table["dataset"]))
    # Per seed first (the mean over a dataset's streams), then over seeds, as above.
    means = (table.groupby(["solver", "threshold", "dwell", "dataset", "seed"])
             [["delay", "steady_false_per_min", "false_per_min"]].mean()
             .groupby(["solver", "threshold", "dwell", "dataset"]).mean())
    lines = ["", "## Decision settings (same probabilities)", "",
             "Switch delay s / false switches per minute of steady locomotion / all false "
             "switches per minute (a wrong mode on the way to the new one, within "
             f"{STEADY} s of a true change, counts only in the last), mean over seeds, for "
             "each threshold and dwell of `decide_modes`; bold: both targets met (delay "
             "≤ 0.3 s, ≤ 1 false switch per minute of steady locomotion).", "",
             "| candidate | threshold | dwell s | " + " | ".join(datasets) + " |",
             "|---|---|---|" + "---|" * len(datasets)]
    for solver in SHORTLIST:
        for threshold, dwell in DECISIONS:
            cells = []
            for dataset in datasets:
                key = (solver, threshold, dwell, dataset)
                if key not in means.index:
                    cells.append("–")
                    continue
                r = means.loc[key]
                text = (f"{r['delay']:.2f} / {r['steady_false_per_min']:.1f} / "
                        f"{r['false_per_min']:.1f}")
                met = r["delay"] <= 0.3 and r["steady_false_per_min"] <= 1
                cells.append(f"**{text}**" if met else text)
            lines.append(f"| {solver} | {threshold} | {dwell} | " + " | ".join(cells) + " |")
    return lines


def command_line(description, argv, here):
    """The recogniser benchmarks' command line (this script's and
    ``benchmarks/recognizer_temperature``'s): the parsed arguments, and either the
    results recorded in ``here`` (``--report-only``) or the streams of the requested
    datasets (torch then runs one thread)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--datasets", default="opencap,cmu,epic5,hamner",
                        help="comma-separated scenarios (default: opencap,cmu,epic5,hamner)")
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 (default 5)")
    parser.add_argument("--data-dir", type=Path, default=DEFAULT_DATA,
                        help="folder holding the shared datasets")
    parser.add_argument("--report-only", action="store_true",
                        help="rewrite results.md from results.json")
    args = parser.parse_args(argv)
    path = here / "results.json"
    if args.report_only:
        if not path.exists():
            parser.error(f"no {path.name} beside the script")
        return args, json.loads(path.read_text()), None
    datasets = args.datasets.split(",")
    unknown = [d for d in datasets if d not in BENCHMARKS]
    if unknown:
        parser.error(f"unknown dataset(s) {unknown}; choose from {sorted(BENCHMARKS)}")
    torch.set_num_threads(1)
    try:
        return args, None, {d: benchmark_streams(d, args.data_dir) for d in datasets}
    except FileNotFoundError as error:
        parser.error(str(error))


def write_results(here, records, seeds, start):
    """``results.json`` in ``here``: the records and the run (revision, date, seconds)."""
    results = {"meta": {"revision": code_revision(), "date": time.strftime("%Y-%m-%d %H:%M"),
                        "seeds": seeds, "seconds": time.perf_counter() - start},
               "records": records}
    (here / "results.json").write_text(json.dumps(results, indent=1) + "\n")
    return results


def main(argv=None):
    start = time.perf_counter()
    args, results, streams = command_line(__doc__.splitlines()[0], argv, HERE)
    if results is None:
        cells = [(d, name, seed) for d, named in streams.items() for name in named
                 for seed in range(args.seeds)]
        first = cells[0]
        check_handover_is_budget_free(streams[first[0]][first[1]], first[2])
        records = []
        for dataset, name, seed in tqdm(cells, desc="recogniser cells", unit="cell"):
            stream = streams[dataset][name]
            estimator, handed = fit_estimator(stream, seed, 1)
            for solver in SOLVERS:
                tick = time.perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", UserWarning)
                    module = solve(estimator, handed.windows, handed.labels, solver,
                                   seed + 104729)
                seconds = time.perf_counter() - tick
                records.append({"dataset": dataset, "stream": name, "seed": seed,
                                "solver": solver, "solve_seconds": seconds,
                                **score(estimator, module, stream,
                                        BENCHMARKS[dataset].sampling_rate,
                                        DECISIONS if solver in SHORTLIST else ())})
        results = write_results(HERE, records, args.seeds, start)
    text = render(results)
    (HERE / "results.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
