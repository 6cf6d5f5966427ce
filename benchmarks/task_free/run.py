"""Task-free inference: recognise the mode, switch heads over time, on every shared dataset.

For each standard scenario (``skprospective.evaluation.BENCHMARKS``) a
``TaskIncrementalRegressor`` at its defaults (replay, summary recogniser) learns the tasks
in order; the held-out end of every task (30 %) is stitched, twice over, into one continuous
stream (``evaluation.stitch_stream``), and predicted four ways
(``evaluation.task_free_evaluation``): with the true task (oracle), window by window from
the recogniser (auto), with decisions over time (switched: probability >= 0.8 for a 0.1 s
dwell, recognised every 0.03 s: the defaults of ``deploy.decide_modes``), and with the heads
blended by the probabilities (soft); a shared-head model (no task needed) learns the same
stream as the reference. Reported per dataset, mean ± sd over seeds: balanced mode accuracy
on steady-state samples (more than 0.3 s after a true change) and overall, mean switch delay
after a true change, false switches per minute, and R² of each way of predicting.

Run: ``python benchmarks/task_free/run.py --seeds 5`` (``--datasets``, ``--data-dir``,
``--max-epochs`` for a quick check, ``--recognizer`` to compare the kinds, ``--jobs 2`` to
run two cells at once, ``--report-only``). Cells run one torch thread each. A dataset's
records in ``results.json`` are replaced when all its cells have finished, so a run
stopped half-way keeps the old records of the datasets it did not finish.
"""

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.metrics import balanced_accuracy_score
from tqdm.auto import tqdm

from skprospective import TaskIncrementalRegressor
from skprospective._provenance import code_revision, environment
from skprospective.deploy import decide_modes
from skprospective.evaluation import (
    BENCHMARKS,
    benchmark_streams,
    mode_metrics,
    steady_state_mask,
    stitch_stream,
)
from skprospective.metrics import r2, rmse

HERE = Path(__file__).resolve().parent
DEFAULT_DATA = Path(os.environ.get("SKPROSPECTIVE_SHARED_DATASETS",
                                   HERE.parents[2] / "shared" / "datasets"))
#: The switcher's defaults: probability, dwell s, recognition period s; steady state: s
#: after a true change.
THRESHOLD, DWELL, PERIOD, STEADY = 0.8, 0.1, 0.03, 0.3
#: (threshold, dwell s, recognition period s or None: every sample); the last rows vary
#: the period (``ModeSwitcher(period=)``) at the default threshold and dwell.
DECISION_GRID = ([(t, d, PERIOD) for t in (0.5, 0.6, 0.8, 0.9) for d in (0.05, 0.1, 0.2, 0.3)]
                 + [(THRESHOLD, DWELL, p) for p in (None, 0.02, 0.05, 0.1)])
#: (``recognizer_classifier``, ``recognizer_window``, ``recognizer_span``,
#: ``recognizer_clip``) settings refitted on the same model's last recogniser training set
#: (paired: same regression, same windows and labels, same seed); None: the whole window,
#: no limit. The first is the default; the second the default before ``recognizer_clip``.
SUB_WINDOWS = (("lda", None, None, 6.0), ("lda", None, None, None), ("lda", 8, None, 6.0),
               ("lda", 12, None, 6.0), ("lda", 16, None, 6.0), ("lda", 8, 16, 6.0),
               ("logistic", None, None, 6.0), ("logistic", 8, 16, 6.0))


class RecordingRegressor(TaskIncrementalRegressor):
    """The estimator, keeping the (windows, task index) parts its last recogniser learned
    from, so that other recognisers can be fitted on exactly the same data."""

    def _update_recognizer(self, parts, seed):
        self.recognizer_parts_ = (parts, seed)
        super()._update_recognizer(parts, seed)


def sub_window_rows(model, X, y, task, rate, steady):
    """Mode and R² metrics of summary recognisers of each :data:`SUB_WINDOWS` setting,
    refitted on the model's last recogniser training set; the model is left as it was."""
    import torch

    from skprospective.estimators._recognizer import fit_recognizer

    parts, seed = model.recognizer_parts_
    windows = torch.cat([w for w, _ in parts])
    labels = torch.cat([torch.full((len(w),), i, dtype=torch.long) for w, i in parts])
    original = (model.recognizer_classifier, model.recognizer_window, model.recognizer_span,
                model.recognizer_clip, model.recognizer_)
    rows = []
    try:
        for classifier, length, span, clip in SUB_WINDOWS:
            model.recognizer_classifier = classifier
            model.recognizer_window, model.recognizer_span = length, span
            model.recognizer_clip = clip
            model.recognizer_ = fit_recognizer(model, windows, labels, seed + 104729)
            per_window, switched, steady_accuracy = recognition(
                model, model.predict_task_proba(X), task, rate, steady)
            rows.append({"classifier": classifier, "length": length, "span": span,
                         "clip": clip,
                         "steady_accuracy": steady_accuracy,
                         **decision_scores(model, task, switched, rate, "switched_"),
                         "r2_auto": r2(y, model.predict(X, task=per_window)),
                         "r2_switched": r2(y, model.predict(X, task=switched)),
                         "r2_soft": r2(y, model.predict(X, task="soft"))})
    finally:
        (model.recognizer_classifier, model.recognizer_window, model.recognizer_span,
         model.recognizer_clip, model.recognizer_) = original
    return rows


def decision_scores(model, task, decided, rate, prefix="", missed=False):
    """The :func:`mode_metrics` of ``decided`` that the records keep, keys prefixed
    (with ``missed``, the number of true changes never followed too)."""
    m = mode_metrics(task, decided, rate, labels=list(model.tasks_))
    scores = {f"{prefix}accuracy": m["balanced_accuracy"],
              f"{prefix}delay": m["mean_switch_delay"],
              f"{prefix}false_per_min": m["false_switches_per_minute"],
              f"{prefix}steady_false_per_min": m["steady_false_switches_per_minute"]}
    if missed:
        scores[f"{prefix}missed"] = m["missed_changes"]
    return scores


def recognition(model, proba, task, rate, steady):
    """The per-window and the switched (:data:`THRESHOLD`, :data:`DWELL`, :data:`PERIOD`) modes of
    ``proba``, and the per-window balanced accuracy on the ``steady`` samples."""
    per_window = np.array(model.tasks_, dtype=object)[proba.argmax(axis=1)]
    switched = decide_modes(proba, model.tasks_, rate, threshold=THRESHOLD, dwell=DWELL,
                            period=PERIOD)
    accuracy = balanced_accuracy_score(task[steady].astype(str),
                                       per_window[steady].astype(str))
    return per_window, switched, accuracy


def nested_rows(frame, column, keys):
    """One row per entry of each record's list ``column``, beside the record's ``keys``
    (name -> value when the record lacks it)."""
    if not len(frame) or column not in frame:
        return []
    return [{**{k: r.get(k, default) for k, default in keys.items()}, **entry}
            for r in frame.to_dict(orient="records") if isinstance(r.get(column), list)
            for entry in r[column]]


def _fit(estimator, stream):
    for label, (X_tr, y_tr, _, _, s_tr, _) in stream.items():
        estimator.partial_fit(X_tr, y_tr, task=label, sequence=s_tr)
    return estimator


def cell(dataset, stream_name, stream, seed, overrides):
    rate = BENCHMARKS[dataset].sampling_rate
    params = {"random_state": seed, **overrides}
    start = time.perf_counter()
    model = _fit(RecordingRegressor(**params), stream)
    shared = _fit(TaskIncrementalRegressor(head="shared", **params), stream)
    seconds = time.perf_counter() - start
    X, y, task = stitch_stream(stream, repeats=2)
    proba = model.predict_task_proba(X)
    steady = steady_state_mask(task, rate, after=STEADY)
    per_window, switched, steady_accuracy = recognition(model, proba, task, rate, steady)
    row = {"dataset": dataset, "stream": stream_name, "seed": seed, "fit_seconds": seconds,
           "minutes": len(task) / rate / 60, "steady_accuracy": steady_accuracy}
    for name, decided in (("auto", per_window), ("switched", switched)):
        row.update(decision_scores(model, task, decided, rate, f"{name}_", missed=True))
    # Other decision settings on the same probabilities (no retraining): the evidence for
    # the switcher's defaults.
    row["decisions"] = []
    for threshold, dwell, period in DECISION_GRID:
        decided = decide_modes(proba, model.tasks_, rate, threshold=threshold, dwell=dwell,
                               period=period)
        row["decisions"].append({"threshold": threshold, "dwell": dwell, "period": period,
                                 **decision_scores(model, task, decided, rate),
                                 "r2": r2(y, model.predict(X, task=decided))})
    row["recognizer_classifier"] = model.recognizer_classifier
    row["recognizer_length"] = getattr(model.recognizer_, "length", None)
    row["recognizer_span"] = getattr(model.recognizer_, "span", None)
    row["recognizer_clip"] = getattr(model.recognizer_, "clip", None)
    row["sub_windows"] = (sub_window_rows(model, X, y, task, rate, steady)
                          if model.recognizer == "summary" else [])
    predictions = {"oracle": model.predict(X, task=task), "auto": model.predict(X, task=per_window),
                   "switched": model.predict(X, task=switched),
                   "soft": model.predict(X, task="soft"), "shared_head": shared.predict(X)}
    for name, pred in predictions.items():
        row[f"r2_{name}"] = r2(y, pred)
        row[f"rmse_{name}"] = rmse(y, pred)
    return row


#: How the tables name each ``recognizer_classifier``.
CLASSIFIERS = {"lda": "LDA", "logistic": "logistic"}

COLUMNS = [("steady_accuracy", "steady-state accuracy (per window)"),
           ("switched_accuracy", "accuracy (switched)"),
           ("switched_delay", "switch delay s"),
           ("switched_false_per_min", "false switches / min"),
           ("switched_steady_false_per_min", "of them in steady locomotion, per min of it"),
           ("r2_oracle", "R² oracle"), ("r2_switched", "R² switched"),
           ("r2_auto", "R² auto"), ("r2_soft", "R² soft"),
           ("r2_shared_head", "R² shared head")]


def render(results):
    frame = pd.DataFrame(results["records"])
    lines = ["# Task-free inference: results", "",
             "Generated by `python benchmarks/task_free/run.py` (see its docstring). Runs: "
             + "; ".join(f"{r['datasets']} ({r.get('recognizer', 'features')} recogniser) "
                         f"at code {r['revision']} ({r['date']}, "
                         f"{r['seeds']} seeds, {r['wall_seconds'] / 60:.0f} min, overrides "
                         f"{r['overrides'] or 'none'})" for r in results["runs"]) + ".", "",
             f"Decisions over time: probability ≥ {THRESHOLD} for {DWELL} s, recognised "
             f"every {PERIOD} s (runs before the period default: every sample). Steady state: "
             f"more than {STEADY} s after a true change. Mean ± sd over seeds (and subjects). "
             "Targets: steady-state accuracy ≥ 0.99 (OpenCap, CMU), delay ≤ 0.3 s, ≤ 1 "
             "false switch per minute of steady locomotion, R² switched within 0.02 of "
             "oracle and above shared head. False switches / min counts every switch to a "
             "wrong mode over the whole stream, also a wrong mode on the way to the new one "
             f"within {STEADY} s of a true change; the next column only those in steady "
             "locomotion, per minute of it (– : runs from before the column).", "",
             "| dataset | recogniser | seeds | " + " | ".join(t for _, t in COLUMNS) + " |",
             "|---|---|---|" + "---|" * len(COLUMNS)]
    if len(frame) and "recognizer" not in frame:
        frame["recognizer"] = "features"
    for dataset in BENCHMARKS:
        for kind in ("summary", "features", "windows"):
            part = frame[(frame["dataset"] == dataset) & (frame["recognizer"].fillna(
                "features") == kind)] if len(frame) else frame
            if part.empty:
                continue
            per_seed = part.reindex(columns=["seed", *(c for c, _ in COLUMNS)]).groupby(
                "seed").mean()  # a metric older records lack is NaN: "–"
            cells = ["–" if per_seed[c].isna().all() else
                     f"{per_seed[c].mean():.3f} ± {per_seed[c].std(ddof=1):.3f}"
                     if len(per_seed) > 1 else f"{per_seed[c].mean():.3f}" for c, _ in COLUMNS]
            label = kind
            if kind == "summary":  # records before recognizer_window: the whole window
                # Records from before recognizer_classifier: the logistic regression.
                classifier = part.get("recognizer_classifier",
                                      pd.Series(dtype=object)).dropna()
                label += f", {CLASSIFIERS[classifier.iloc[0] if len(classifier) else 'logistic']}"
                lengths = part.get("recognizer_length", pd.Series(dtype=float)).dropna()
                spans = part.get("recognizer_span", pd.Series(dtype=float)).dropna()
                reads = (f" over the newest {int(spans.iloc[0])}" if len(spans)
                         else "")
                label += (f" (sub-windows of {int(lengths.iloc[0])}{reads})" if len(lengths)
                          else f" (one summary{reads or ' of the whole window'})")
                # Records from before recognizer_clip: statistics unlimited.
                clips = part.get("recognizer_clip", pd.Series(dtype=float)).dropna()
                if len(clips):
                    label += f", statistics within ±{clips.iloc[0]:g} sd"
            lines.append(f"| {dataset} | {label} | {len(per_seed)} | " + " | ".join(cells)
                         + " |")
    lines += decision_table(frame)
    lines += sub_window_table(frame)
    return "\n".join(lines) + "\n"


def sub_window_table(frame):
    """Each summary classifier and sub-window length against the model's own recogniser
    (its classifier on the whole window), paired per cell."""
    from scipy.stats import wilcoxon

    rows = nested_rows(frame, "sub_windows", {
        **dict.fromkeys(["dataset", "stream", "seed", "revision", "recognizer_clip"]),
        "recognizer_classifier": "logistic"})  # records from before the parameters
    if not rows:
        return []
    table = pd.DataFrame(rows)
    if "classifier" not in table:
        table["classifier"] = None
    table["classifier"] = table["classifier"].astype(object).fillna("logistic")
    table["recognizer_classifier"] = table["recognizer_classifier"].fillna("logistic")
    table["length"] = table["length"].fillna(0).astype(int)  # 0: the whole window
    if "span" not in table:  # records from before recognizer_span
        table["span"] = np.nan
    table["span"] = table["span"].fillna(0).astype(int)  # 0: the whole window
    for column in ("clip", "recognizer_clip"):  # records from before recognizer_clip
        if column not in table:
            table[column] = np.nan
        table[column] = table[column].astype(float).fillna(0.0)  # 0: no limit
    metrics = ["steady_accuracy", "switched_accuracy", "switched_delay",
               "switched_false_per_min", "switched_steady_false_per_min", "r2_auto",
               "r2_switched", "r2_soft"]
    table = table.reindex(columns=[*table.columns.drop(metrics, errors="ignore"), *metrics])
    lines = ["", "## Summary classifiers and sub-windows (same models)", "",
             "Per cell, the summary recogniser refitted on the very windows and labels its "
             "model's last recogniser learned from, with `recognizer_classifier` (LDA, the "
             "default, or the logistic regression, the default before it), "
             "`recognizer_window` L (– : one "
             "summary of the whole window, the default; `\"auto\"` is 16 of the 32 "
             "samples) and `recognizer_span` (\"over the newest S\": the sub-windows "
             "inside the newest S samples only), statistics within ±c sd "
             "(`recognizer_clip`, – : no limit); decisions as above. "
             "Mean ± sd over cells (seeds; on Hamner seeds × subjects); Δ: steady-state "
             "accuracy minus the model's own recogniser's (its classifier, whole window, "
             "limit) in the same cell, with the Wilcoxon signed-rank p over cells.",
             "", "| dataset | classifier | L | limit | cells | steady-state accuracy | Δ steady (p) | accuracy "
             "(switched) | switch delay s | false switches / min | of them in steady "
             "locomotion, per min of it | R² auto | R² switched | R² soft | code |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for dataset in BENCHMARKS:
        part = table[table["dataset"] == dataset]
        if part.empty:
            continue
        key = ["stream", "seed"]
        own = part["classifier"] == part["recognizer_classifier"]
        base = part[own & (part["length"] == 0) & (part["span"] == 0)
                    & (part["clip"] == part["recognizer_clip"])].set_index(key)[
            "steady_accuracy"]
        for (classifier, length, span, clip), group in part.groupby(
                ["classifier", "length", "span", "clip"], sort=True):
            cells = ["–" if group[m].isna().all() else  # older records lack a metric
                     f"{group[m].mean():.3f} ± {group[m].std(ddof=1):.3f}"
                     if len(group) > 1 else f"{group[m].mean():.3f}" for m in metrics]
            delta = "–"
            if (length or span or classifier != group["recognizer_classifier"].iloc[0]
                    or clip != group["recognizer_clip"].iloc[0]):
                diff = (group.set_index(key)["steady_accuracy"] - base).dropna()
                p = wilcoxon(diff).pvalue if len(diff) >= 5 and diff.abs().sum() else np.nan
                delta = f"{diff.mean():+.3f} (p {p:.3g})"
            revisions = ",".join(sorted(set(group["revision"])))
            label = (f"{length or 'one summary'} over the newest {span}" if span
                     else f"{length or '–'}")
            limit = f"±{clip:g}" if clip else "–"
            lines.append(f"| {dataset} | {CLASSIFIERS[classifier]} | {label} | {limit} | "
                         f"{len(group)} | {cells[0]} | "
                         f"{delta} | " + " | ".join(cells[1:]) + f" | {revisions} |")
    return lines


def decision_table(frame):
    """Switched accuracy, delay, false switches and R² per decision setting and dataset."""
    rows = nested_rows(frame, "decisions",
                       {"dataset": None, "recognizer": "features", "seed": None})
    if not rows:
        return []
    table = pd.DataFrame(rows)
    lines = ["", "## Decision settings (same probabilities, no retraining)", "",
             "Mean over seeds (and subjects) for each threshold, dwell and recognition "
             "period of `decide_modes` (period –: the recogniser on every sample; runs "
             "before the period existed have no period rows); the row in bold is the "
             f"default (probability {THRESHOLD}, dwell {DWELL} s, every {PERIOD} s), the "
             "setting used above.", "",
             "| dataset | recogniser | threshold | dwell s | period s | accuracy (switched) | "
             "switch delay s | false switches / min | of them in steady locomotion, per "
             "min of it | R² switched |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for column in ("period", "steady_false_per_min"):
        if column not in table:
            table[column] = np.nan
    table["period"] = table["period"].fillna(0.0)  # 0: every sample (groupby drops NaN)
    keys = ["dataset", "recognizer", "threshold", "dwell", "period"]
    means = table.groupby(keys, sort=False)[["accuracy", "delay", "false_per_min",
                                            "steady_false_per_min", "r2"]].mean()
    for r in means.reset_index().to_dict(orient="records"):
        bold = "**" if (r["threshold"], r["dwell"], r["period"]) == (THRESHOLD, DWELL, PERIOD) \
            else ""
        period = "–" if r["period"] == 0 else f"{r['period']:g}"
        steady = ("–" if np.isnan(r["steady_false_per_min"])
                  else f"{r['steady_false_per_min']:.2f}")
        lines.append(f"| {r['dataset']} | {r['recognizer']} | {bold}{r['threshold']}{bold} | "
                     f"{bold}{r['dwell']}{bold} | {bold}{period}{bold} | {r['accuracy']:.3f} | "
                     f"{r['delay']:.3f} | {r['false_per_min']:.2f} | {steady} | "
                     f"{r['r2']:.3f} |")
    return lines


def merge_dataset(results, records, run):
    """Replace the old records of ``records``' dataset and recogniser with them (all the
    cells of that dataset) and describe the run so far: ``run`` (this run's entry, its
    finished datasets in ``run["datasets"]``) is added or kept; an earlier run keeps the
    datasets it still has records of, and goes when it has none."""
    dataset, recognizer = records[0]["dataset"], run["recognizer"]
    results["records"] = sorted(
        [r for r in results["records"] if r["dataset"] != dataset
         or r.get("recognizer", "features") != recognizer] + records,
        key=lambda r: (r["dataset"], r.get("recognizer", "features"), r["stream"],
                       r["seed"]))
    described = {(rec["revision"], rec["dataset"], rec.get("recognizer", "features"))
                 for rec in results["records"]}
    runs = []
    for old in results["runs"]:
        if old is run:
            continue
        if old["datasets"] and old.get("recognizer", "features") == recognizer:
            kept = [d for d in old["datasets"].split(",")
                    if (old["revision"], d, recognizer) in described
                    and not (old["revision"] == run["revision"] and d == dataset)]
            old = {**old, "datasets": ",".join(kept)}
        if any((old["revision"], d, old.get("recognizer", "features")) in described
               for d in old["datasets"].split(",") if d):
            runs.append(old)
    results["runs"] = runs + [run]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--datasets", default="opencap,cmu,epic5,hamner",
                        help="comma-separated scenarios (default: opencap,cmu,epic5,hamner)")
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 (default 5)")
    parser.add_argument("--data-dir", type=Path, default=DEFAULT_DATA,
                        help="folder holding the shared datasets")
    parser.add_argument("--max-epochs", type=int, default=None,
                        help="override max_epochs (a quick check of the script, not a result)")
    parser.add_argument("--recognizer", choices=("summary", "features", "windows"),
                        default="summary",
                        help="the estimators' recognizer (default: summary, the default)")
    parser.add_argument("--recognizer-window", type=int, default=None,
                        help="the estimators' recognizer_window (default: theirs)")
    parser.add_argument("--jobs", type=int, default=1,
                        help="cells run at once, one process and one torch thread each")
    parser.add_argument("--report-only", action="store_true",
                        help="rewrite results.md from results.json")
    args = parser.parse_args(argv)
    path = HERE / "results.json"
    results = json.loads(path.read_text()) if path.exists() else {"runs": [], "records": []}
    if not args.report_only:
        unknown = [d for d in args.datasets.split(",") if d not in BENCHMARKS]
        if unknown:
            print(f"run.py: error: unknown dataset(s) {unknown}", file=sys.stderr)
            return 2
        overrides = {} if args.max_epochs is None else {"max_epochs": args.max_epochs}
        overrides["recognizer"] = args.recognizer
        if args.recognizer_window is not None:
            overrides["recognizer_window"] = args.recognizer_window
        datasets = [d for d in args.datasets.split(",")
                    if BENCHMARKS[d].folder is None
                    or (args.data_dir / BENCHMARKS[d].folder).is_dir()]
        start, revision = time.perf_counter(), code_revision()
        cells = [(d, name, stream, seed) for d in datasets
                 for name, stream in benchmark_streams(d, args.data_dir).items()
                 for seed in range(args.seeds)]
        expected = {d: sum(c[0] == d for c in cells) for d in datasets}
        run = {"revision": revision, "recognizer": args.recognizer, "datasets": "",
               "seeds": args.seeds, "overrides": overrides, "environment": environment()}
        new = []
        with ProcessPoolExecutor(max(1, args.jobs)) as pool:
            futures = [pool.submit(cell, d, name, stream, seed, overrides)
                       for d, name, stream, seed in cells]
            for future in tqdm(as_completed(futures), total=len(futures),
                               desc="task-free cells"):
                new.append({**future.result(), "revision": revision,
                            "recognizer": args.recognizer})
                finished = [r for r in new if r["dataset"] == new[-1]["dataset"]]
                if len(finished) < expected[new[-1]["dataset"]]:
                    continue
                # Only a dataset whose cells all finished replaces its old records, so
                # a run stopped half-way leaves the unfinished ones as they were.
                run.update(date=time.strftime("%Y-%m-%d %H:%M"),
                           wall_seconds=time.perf_counter() - start,
                           datasets=",".join(filter(None, [run["datasets"],
                                                           new[-1]["dataset"]])))
                merge_dataset(results, finished, run)
                path.write_text(json.dumps(results, indent=1) + "\n")
    (HERE / "results.md").write_text(render(results))
    print(render(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
