"""Mode recogniser: limiting its standardised statistics (``recognizer_clip``).

The summary recogniser is a linear classifier (shrinkage LDA) of standardised per-channel
window statistics. A linear model extrapolates: a glitch in one channel, a spike tens of
training sds out, outvotes the other channels and switches the mode (on the OpenCap
stream a 0.3 s stretch of a held-out sit-to-stand reads "drop jump" because one channel's
sd is 39 training sds out). ``recognizer_clip=c`` limits each standardised statistic to
±c when the recogniser runs. For each standard scenario and seed a
``TaskIncrementalRegressor`` (replay) learns the tasks in order exactly as in
``benchmarks/recognizer_training`` (``max_epochs=1, min_steps=0``: the recogniser's
windows do not depend on the regression's budget, which that script checks); its LDA is
refitted on the windows it was handed after the last task with each limit of
:data:`CANDIDATES` (None: no limit, the behaviour before the parameter; "fitted
limited": the classifier also fitted on the limited statistics) and scored as that
benchmark scores: the held-out end of every task stitched twice into one stream,
balanced accuracy on steady-state windows, decisions over time (probability >= 0.8 for
0.1 s): switch delay, false switches per minute of the stream and of steady locomotion,
and the share of the stream's windows with a statistic beyond the limit.

Run: ``python benchmarks/recognizer_clip/run.py [--seeds 5] [--datasets
opencap,cmu,epic5,hamner] [--data-dir ../shared/datasets]``. Writes ``results.json`` and
``results.md``. One process, one torch thread.
"""

import importlib.util
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from tqdm.auto import tqdm

from skprospective.estimators._recognizer import fit_lda, new_recognizer
from skprospective.evaluation import BENCHMARKS, stitch_stream
from skprospective.nn._recognizer import summary_statistics

HERE = Path(__file__).resolve().parent


def _recognizer_benchmark():
    """``benchmarks/recognizer_training/run.py``: its estimator, windows and scoring."""
    path = HERE.parent / "recognizer_training" / "run.py"
    spec = importlib.util.spec_from_file_location("benchmark_recognizer_training", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


TRAINING = _recognizer_benchmark()
#: Candidate -> (limit in training sds or None, fitted on the limited statistics).
CANDIDATES = {
    "no limit (the default before recognizer_clip)": (None, False),
    "±4 sd": (4.0, False),
    "±6 sd (the default)": (6.0, False),
    "±10 sd": (10.0, False),
    "±6 sd, fitted limited": (6.0, True),
}
#: What every other candidate is compared with, cell by cell.
BASELINE = "no limit (the default before recognizer_clip)"
METRICS = [("steady_accuracy", "steady-state accuracy (per window)"),
           ("switched_accuracy", "accuracy (switched)"), ("delay", "switch delay s"),
           ("false_per_min", "false switches / min"),
           ("steady_false_per_min", "of them in steady locomotion, per min of it"),
           ("missed_share", "segments never recognised"),
           ("limited_share", "stream windows with a statistic beyond the limit")]


def limited_recognizer(estimator, windows, labels, clip, fitted_limited=False):
    """The estimator's summary recogniser (whole window, LDA) refitted on ``windows``
    with statistics limited to ±``clip`` sds (None: unlimited); with
    ``fitted_limited`` the LDA is also fitted on the limited statistics."""
    module = new_recognizer(estimator, "summary", len(estimator.tasks_), clip=clip)
    inputs = module.fit_scaling(windows)
    if fitted_limited and clip is not None:
        inputs = inputs.clamp(-clip, clip)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        fit_lda(module.out, inputs.double().numpy(), labels.numpy())
    return module.eval()


def stream_statistics(estimator, stream):
    """The whole-window summary statistics of the stitched stream's windows (the same
    for every candidate: computed once per cell)."""
    X, _, _ = stitch_stream(stream, repeats=2)
    windows, _ = estimator._inference_inputs(X, None, None, need_task=False)
    with torch.no_grad():
        return summary_statistics(windows)


def limited_share(module, statistics):
    """Share of the windows whose ``statistics`` have a standardised value beyond the
    module's limit (0 without one)."""
    if module.clip is None:
        return 0.0
    z = (statistics - module.stat_mean) / module.stat_scale
    return float((z.abs() > module.clip).any(dim=1).double().mean())


def run_cell(stream, seed, rate):
    estimator, handed = TRAINING.fit_estimator(stream, seed, 1)
    statistics = stream_statistics(estimator, stream)
    rows = []
    for name, (clip, fitted_limited) in CANDIDATES.items():
        module = limited_recognizer(estimator, handed.windows, handed.labels, clip,
                                    fitted_limited)
        scores = TRAINING.score(estimator, module, stream, rate)
        scores.pop("decisions")
        rows.append({"candidate": name, **scores,
                     "limited_share": limited_share(module, statistics)})
    return rows


def _paired_delta(cells, name):
    """Mean difference of ``name`` minus :data:`BASELINE` over paired cells, how many
    cells are higher / lower, and the Wilcoxon signed-rank p (nan: fewer than 5 cells
    or no difference)."""
    from scipy.stats import wilcoxon

    diff = (cells.loc[name] - cells.loc[BASELINE]).dropna()
    p = wilcoxon(diff).pvalue if len(diff) >= 5 and diff.abs().sum() else np.nan
    return (f"{diff.mean():+.4f}, higher / lower in {int((diff > 0).sum())} / "
            f"{int((diff < 0).sum())} of {len(diff)}, p {p:.2g}")


def render(results):
    frame = pd.DataFrame(results["records"])
    meta = results["meta"]
    lines = ["# Mode recogniser: limits on its standardised statistics", "",
             f"Generated by `python benchmarks/recognizer_clip/run.py` (see its docstring) "
             f"at code {meta['revision']}, {meta['date']}, {meta['seeds']} seeds, "
             f"{meta['seconds'] / 60:.0f} min, one process and one torch thread. The "
             "default recogniser (whole-window shrinkage LDA) refitted on the windows the "
             "estimator hands it after the last task, its standardised statistics limited "
             "to ±c training sds when it runs (`recognizer_clip`); decisions over time: "
             f"probability >= {TRAINING.THRESHOLD} for {TRAINING.DWELL} s; steady state: "
             f"more than {TRAINING.STEADY} s after a true change. Mean ± sd over seeds of "
             "the mean over the dataset's streams (Hamner: 7 subjects). Δ: steady-state "
             "accuracy, and false switches per minute of steady locomotion, minus those "
             "of the unlimited recogniser in the same cell (seed and stream): mean, cells "
             "where it is higher / lower, and the Wilcoxon signed-rank p over cells.", "",
             "| dataset | limit | " + " | ".join(t for _, t in METRICS)
             + " | Δ steady accuracy | Δ steady false / min |",
             "|---|---|" + "---|" * (len(METRICS) + 2)]
    for dataset in dict.fromkeys(frame["dataset"]):
        part = frame[frame["dataset"] == dataset]
        per_seed = part.groupby(["candidate", "seed"])[[c for c, _ in METRICS]].mean()
        cells = part.set_index(["candidate", "stream", "seed"])
        for name in CANDIDATES:
            if name not in per_seed.index.get_level_values(0):
                continue
            values = per_seed.loc[name]
            row = [f"{values[c].mean():.3f} ± {values[c].std(ddof=1):.3f}"
                   if len(values) > 1 else f"{values[c].mean():.3f}" for c, _ in METRICS]
            deltas = ["", ""]
            if name != BASELINE:
                deltas = [_paired_delta(cells[column], name)
                          for column in ("steady_accuracy", "steady_false_per_min")]
            lines.append(f"| {dataset} | {name} | " + " | ".join(row + deltas) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    start = time.perf_counter()
    args, results, streams = TRAINING.command_line(__doc__.splitlines()[0], argv, HERE)
    if results is None:
        cells = [(d, name, seed) for d, named in streams.items() for name in named
                 for seed in range(args.seeds)]
        records = []
        for dataset, name, seed in tqdm(cells, desc="recogniser-limit cells", unit="cell"):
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
