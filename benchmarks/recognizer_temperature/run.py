"""Mode recogniser: does a temperature on the LDA logits make the decision threshold bite?

The default summary recogniser (shrinkage LDA) gives sharp posteriors: the decisions of
``decide_modes`` hardly change between thresholds 0.5 and 0.8
(``benchmarks/recognizer_training/results.md``), so a short misrecognition passes the
threshold. Dividing the logits by a temperature T > 1 flattens the posterior (the most
likely mode, and so the per-window accuracy, does not change) and makes a switch need
a larger margin. For each standard scenario and seed a ``TaskIncrementalRegressor``
(replay) learns the tasks in order, exactly as in ``benchmarks/recognizer_training``
(``max_epochs=1, min_steps=0``: the recogniser's windows do not depend on the
regression's budget, which that script checks); its LDA is refitted on the windows it
was handed after the last task and scored at fixed temperatures and at the temperature
that minimises the log-loss of out-of-fold logits (5 folds, each a contiguous fifth of
every task's windows, so that overlapping windows of one stretch of gait do not sit on
both sides). Scored as the recogniser benchmark scores: the held-out end of every task
stitched twice into one stream, decisions over time at each threshold and dwell of
:data:`DECISIONS`, switch delay, all false switches per minute of the stream and those
in steady locomotion (more than 0.3 s after a true change) per minute of it.

Run: ``python benchmarks/recognizer_temperature/run.py [--seeds 5] [--datasets
opencap,cmu,epic5,hamner] [--data-dir ../shared/datasets]``. Writes ``results.json`` and
``results.md``. One process, one torch thread.
"""

import importlib.util
import sys
import time
import warnings
from copy import deepcopy
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from scipy.optimize import minimize_scalar
from scipy.special import log_softmax
from tqdm.auto import tqdm

from skprospective.estimators._recognizer import fit_lda, new_recognizer
from skprospective.evaluation import BENCHMARKS

HERE = Path(__file__).resolve().parent


def _recognizer_benchmark():
    """``benchmarks/recognizer_training/run.py``: its estimator, windows and scoring."""
    path = HERE.parent / "recognizer_training" / "run.py"
    spec = importlib.util.spec_from_file_location("benchmark_recognizer_training", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


TRAINING = _recognizer_benchmark()
#: Fixed temperatures; "fitted" (the out-of-fold one) is scored beside them.
TEMPERATURES = (1.0, 2.0, 4.0, 8.0, 16.0)
#: (threshold, dwell s) of ``decide_modes`` scored for every temperature.
DECISIONS = [(t, d) for t in (0.5, 0.8, 0.9, 0.95) for d in (0.05, 0.1, 0.15)]
THRESHOLD, DWELL = TRAINING.THRESHOLD, TRAINING.DWELL
FOLDS = 5


def out_of_fold_logits(inputs, labels, n_tasks, folds=FOLDS):
    """LDA logits of every window from a fit without its fold (a contiguous
    ``1/folds`` of its task's windows); rows of a fold that would leave a task out of
    training stay NaN."""
    fold = np.zeros(len(labels), dtype=int)
    for task in np.unique(labels):
        where = np.flatnonzero(labels == task)
        fold[where] = np.arange(len(where)) * folds // len(where)
    logits = np.full((len(labels), n_tasks), np.nan)
    layer = torch.nn.Linear(inputs.shape[1], n_tasks).double()
    for k in range(folds):
        train = fold != k
        if set(np.unique(labels[train])) != set(np.unique(labels)):
            continue
        fit_lda(layer, inputs[train], labels[train])
        with torch.inference_mode():
            logits[~train] = layer(torch.as_tensor(inputs[~train])).numpy()
    return logits


def fitted_temperature(logits, labels):
    """The temperature that minimises the mean log-loss of ``logits`` (rows with NaN
    left out), searched on a log scale between e^-3 and e^5."""
    keep = ~np.isnan(logits).any(axis=1)
    logits, labels = logits[keep], labels[keep]

    def loss(log_t):
        return -log_softmax(logits / np.exp(log_t), axis=1)[np.arange(len(labels)),
                                                              labels].mean()

    return float(np.exp(minimize_scalar(loss, bounds=(-3, 5), method="bounded").x))


def default_recognizer(estimator, windows, labels):
    """The estimator's summary LDA refitted on ``windows``, and the scaled inputs it was
    fitted on."""
    module = new_recognizer(estimator, "summary", len(estimator.tasks_),
                            clip=estimator.recognizer_clip)
    inputs = module.fit_scaling(windows)
    fit_lda(module.out, inputs.double().numpy(), labels.numpy())
    return module.eval(), inputs


def tempered(module, temperature):
    """A copy of ``module`` whose logits are divided by ``temperature``."""
    copy = deepcopy(module)
    with torch.no_grad():
        copy.out.weight /= temperature
        copy.out.bias /= temperature
    return copy


def run_cell(stream, seed, rate):
    estimator, handed = TRAINING.fit_estimator(stream, seed, 1)
    module, inputs = default_recognizer(estimator, handed.windows, handed.labels)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # one-sample tasks in a fold
        fitted = fitted_temperature(
            out_of_fold_logits(inputs.double().numpy(), handed.labels.numpy(),
                               len(estimator.tasks_)), handed.labels.numpy())
    return [{"temperature": name, "value": temperature,
             **TRAINING.score(estimator, tempered(module, temperature), stream, rate,
                              DECISIONS)}
            for name, temperature in [*((str(t), t) for t in TEMPERATURES),
                                      ("fitted", fitted)]]


def render(results):
    frame = pd.DataFrame(results["records"])
    meta = results["meta"]
    rows = [{k: r[k] for k in ("dataset", "stream", "seed", "temperature", "value",
                               "steady_accuracy")} | d
            for r in frame.to_dict(orient="records") for d in r["decisions"]]
    table = pd.DataFrame(rows)
    metrics = ["delay", "steady_false_per_min", "false_per_min", "switched_accuracy",
               "missed_share"]
    # Per seed the mean over the dataset's streams (Hamner: 7 subjects), then over seeds.
    per_seed = table.groupby(["dataset", "temperature", "threshold", "dwell", "seed"])[
        metrics + ["value"]].mean()
    means = per_seed.groupby(["dataset", "temperature", "threshold", "dwell"]).mean()
    order = [str(t) for t in TEMPERATURES] + ["fitted"]
    datasets = list(dict.fromkeys(frame["dataset"]))
    fitted = means.xs("fitted", level="temperature")["value"].groupby("dataset").mean()
    accuracy = frame.groupby(["dataset", "seed"])["steady_accuracy"].mean().groupby(
        "dataset").mean()

    def cell(dataset, temperature, threshold, dwell):
        r = means.loc[(dataset, temperature, threshold, dwell)]
        text = (f"{r['delay']:.2f} / {r['steady_false_per_min']:.1f} / "
                f"{r['false_per_min']:.1f} / {100 * r['missed_share']:.0f} %")
        met = (r["delay"] <= 0.3 and r["steady_false_per_min"] <= 1
               and r["missed_share"] == 0)
        return f"**{text}**" if met else text

    header = ("| " + " | ".join(f"{d} (T fitted: {fitted[d]:.0f}; steady-state accuracy "
                                 f"{accuracy[d]:.3f})" for d in datasets) + " |")
    lines = ["# Mode recogniser: a temperature on the LDA logits", "",
             f"Generated by `python benchmarks/recognizer_temperature/run.py` (see its "
             f"docstring) at code {meta['revision']}, {meta['date']}, {meta['seeds']} seeds, "
             f"{meta['seconds'] / 60:.0f} min, one process and one torch thread. The "
             "default recogniser (whole-window LDA) refitted on the windows the estimator "
             "hands it after the last task, its logits divided by T (\"fitted\": the T of "
             f"least log-loss on {FOLDS}-fold out-of-fold logits; its mean over seeds and "
             "streams heads each column). The per-window accuracy does not depend on T. "
             "Cells: switch delay s (over the true changes that were followed) / false "
             "switches per minute of steady locomotion / all false switches per minute / "
             "the share of the stream's segments (one true mode, from its start to the "
             "next change) never decided as their mode, mean over seeds (of the mean over "
             "the dataset's streams); bold: delay ≤ 0.3 s, ≤ 1 false switch per minute of "
             "steady locomotion and no segment missed. A switcher that seldom switches has "
             "few false switches and a short mean delay over the few changes it follows: "
             "read the last number first.", "",
             f"## At the default decisions (threshold {THRESHOLD}, dwell {DWELL} s)", "",
             "| T " + header, "|---|" + "---|" * len(datasets)]
    for temperature in order:
        lines.append(f"| {temperature} | " + " | ".join(
            cell(d, temperature, THRESHOLD, DWELL) for d in datasets) + " |")
    lines += ["", "## Every decision setting", "",
              "| T | threshold | dwell s " + header, "|---|---|---|" + "---|" * len(datasets)]
    for temperature in order:
        for threshold, dwell in DECISIONS:
            lines.append(f"| {temperature} | {threshold} | {dwell} | " + " | ".join(
                cell(d, temperature, threshold, dwell) for d in datasets) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    start = time.perf_counter()
    args, results, streams = TRAINING.command_line(__doc__.splitlines()[0], argv, HERE)
    if results is None:
        cells = [(d, name, seed) for d, named in streams.items() for name in named
                 for seed in range(args.seeds)]
        records = []
        for dataset, name, seed in tqdm(cells, desc="temperature cells", unit="cell"):
            for row in run_cell(streams[dataset][name], seed,
                                BENCHMARKS[dataset].sampling_rate):
                records.append({"dataset": dataset, "stream": name, "seed": seed, **row})
        results = TRAINING.write_results(HERE, records, args.seeds, start)
    text = render(results)
    (HERE / "results.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
