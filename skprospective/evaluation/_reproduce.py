"""``reproduce``: test every claim of Dey et al. (TMLR 2025) on real data, over seeds.

The experiments, the paired tests and the verdicts live here; the figures, the HTML and
Markdown report live in :mod:`._report`. Each claim of the paper is a *section*: the runs
it needs (task-incremental cells through :func:`run_grid`, joint multitask fits, the
closed-loop study), the comparisons it makes (paired over seeds, or subjects x seeds),
Wilcoxon signed-rank tests Bonferroni-corrected over the section's comparisons, and a
verdict from the rule in :func:`decide_verdict`.

Runs are scheduled section by section (a section only adds the models earlier sections
did not train), all on the active joblib backend with one progress bar, so each section's
verdict is printed as soon as its runs are done. Every number goes to ``results.json``.
"""

import json
import os
import platform
import sys
import threading
import time
import warnings
from contextlib import nullcontext
from dataclasses import asdict, dataclass, field, fields
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd
from joblib import Parallel, delayed, parallel_backend
from scipy import stats
from sklearn.base import clone
from sklearn.exceptions import ConvergenceWarning

from .._provenance import code_revision
from ._grid import _scattered, run_grid
from ._probes import probe
from ._robustness import fgsm_sweep, noise_sweep
from ._scenarios import BENCHMARKS, benchmark_streams
from ._shift import js_distance, shift_trend
from ._stability import lyapunov_exponents
from ._statistics import compare

__all__ = ["ReproduceResult", "Section", "decide_verdict", "paired_comparison", "reproduce"]

VERDICTS = ("holds", "does not hold", "inconclusive")

#: The verdict rule, as written in every report.
VERDICT_RULE = (
    "Each comparison pairs the two models' scores (one pair per seed, or per subject and "
    "seed), with the difference oriented so that a positive value is the direction the "
    "paper claims. **holds**: the Bonferroni-corrected Wilcoxon p < 0.05 and the mean "
    "difference is positive. **does not hold**: corrected p < 0.05 with a negative mean "
    "difference, or the upper end of the 95 % t-interval of the mean difference lies below "
    "the smallest effect worth having (+0.005 R² unless the comparison says otherwise): the "
    "data exclude a benefit of that size. **inconclusive**: anything else. A section "
    "holds when all of its comparisons hold, does not hold when at least one does not "
    "hold, and is inconclusive otherwise."
)

# --------------------------------------------------------------------------- configuration


@dataclass(frozen=True)
class _Config:
    """What one reproduction runs (a mode's settings, plus private overrides for tests)."""

    mode: str
    seeds: tuple
    datasets: tuple
    max_epochs: object = None  # None: the estimators' default budget
    dynamics_epochs: object = None  # None: the strategies' default
    step: int = 1  # keep every step-th sample of each task part
    max_tasks: object = None  # keep the first max_tasks tasks of every stream
    noise_levels: tuple = (0.0, 0.1, 0.25, 0.5, 1.0)
    fgsm_taus: tuple = (0.0, 0.05, 0.1, 0.25, 0.5)
    n_repeats: int = 5
    probe_cv: int = 5
    closed_loop: bool = True
    closed_loop_sensing: object = None  # None: the study's default scenarios
    closed_loop_models: object = None  # None: the study's default models
    models: object = None  # None: every model
    preset: object = None  # the private preset the settings came from (tests)
    min_effect: float = 0.005
    alpha: float = 0.05


_MODES = {
    "quick": dict(seeds=3, datasets=("opencap",), max_epochs=2, dynamics_epochs=5, step=3,
                  n_repeats=2, closed_loop_sensing=("onboard",),
                  closed_loop_models=("replay", "prospective g H1", "matched noise g H1")),
    "full": dict(seeds=10, datasets=("opencap", "epic5", "cmu", "hamner"), n_repeats=5),
    # The private configuration of the end-to-end test: seconds, not minutes.
    "tiny": dict(seeds=2, datasets=("opencap",), max_epochs=1, dynamics_epochs=1, step=4,
                 max_tasks=2, noise_levels=(0.0, 0.5), fgsm_taus=(0.0, 0.1), n_repeats=1,
                 probe_cv=2, closed_loop=False),
}


def _make_config(mode, seeds, overrides):
    if mode not in ("quick", "full"):
        raise ValueError(f"mode must be 'quick' or 'full', got {mode!r}.")
    settings = dict(_MODES[mode])
    overrides = dict(overrides or {})
    if "preset" in overrides:
        settings = dict(_MODES[overrides["preset"]], preset=overrides.pop("preset"))
    settings.update(overrides)
    if seeds is not None:
        settings["seeds"] = seeds
    n = settings["seeds"]
    if isinstance(n, (int, np.integer)):
        if n < 1:
            raise ValueError(f"seeds must be at least 1, got {n}.")
        settings["seeds"] = tuple(range(int(n)))
    else:
        settings["seeds"] = tuple(int(s) for s in n)
        if not settings["seeds"]:
            raise ValueError("seeds is empty: give at least one seed.")
    for name in ("datasets", "noise_levels", "fgsm_taus", "closed_loop_sensing",
                 "closed_loop_models"):
        if settings.get(name) is not None:
            settings[name] = tuple(settings[name])
    if settings.get("models") is not None:
        settings["models"] = tuple(settings["models"])
    unknown = [d for d in settings["datasets"] if d not in BENCHMARKS]
    if unknown:
        raise ValueError(f"unknown dataset(s) {unknown}; choose from {sorted(BENCHMARKS)}.")
    return _Config(mode=mode, **settings)


# --------------------------------------------------------------------------- models


@dataclass(frozen=True)
class _Model:
    kind: str  # "incremental" (task by task), "joint" (all tasks at once) or "classic"
    strategy: str = None  # short name in skprospective.strategies.STRATEGIES
    head: str = "task"
    base: str = None  # classic: "ridge" or "forest"
    analyse: bool = False  # run the robustness/probe/Lyapunov analyses in the worker


#: Every model a report can train, by its display name.
MODELS = {
    "replay": _Model("incremental", "replay", analyse=True),
    "prospective": _Model("incremental", "prospective", analyse=True),
    "replay, shared head": _Model("incremental", "replay", "shared"),
    "prospective, shared head": _Model("incremental", "prospective", "shared"),
    "joint replay": _Model("joint", "replay"),
    "joint prospective": _Model("joint", "prospective"),
    "joint replay, shared head": _Model("joint", "replay", "shared"),
    "joint prospective, shared head": _Model("joint", "prospective", "shared"),
    "none": _Model("incremental", "none"),
    "EWC": _Model("incremental", "ewc"),
    "SI": _Model("incremental", "si"),
    "PNN": _Model("incremental", "pnn"),
    "GEM": _Model("incremental", "gem"),
    "Gaussian noise": _Model("incremental", "noise"),
    "matched noise": _Model("incremental", "matched_noise"),
    "ridge": _Model("classic", base="ridge"),
    "random forest": _Model("classic", base="forest"),
}


def _default_params():
    """The estimators' current defaults (read, never written down here)."""
    from ..estimators import TaskIncrementalRegressor

    return TaskIncrementalRegressor().get_params(deep=False)


def make_model(name, config):
    """An unfitted estimator for model ``name``: the defaults plus the budget override.

    Parameters
    ----------
    name : str
        A key of :data:`MODELS`.
    config : _Config
        Supplies ``max_epochs`` and ``dynamics_epochs`` (None keeps the defaults). A
        reduced ``max_epochs`` is a budget in epochs alone (``min_steps=0``), so the
        quick report's budget is what it says.

    Returns
    -------
    estimator : estimator
        A ``TaskIncrementalRegressor`` or a ``PerTaskRegressor``.

    Examples
    --------
    >>> from skprospective.evaluation._reproduce import _make_config, make_model
    >>> est = make_model("prospective, shared head", _make_config("quick", 3, None))
    >>> est.head, est.max_epochs, est.min_steps, est.strategy.dynamics_epochs
    ('shared', 2, 0, 5)
    """
    from ..estimators import PerTaskRegressor, TaskIncrementalRegressor
    from ..strategies import STRATEGIES

    spec = MODELS[name]
    if spec.kind == "classic":
        from sklearn.ensemble import RandomForestRegressor
        from sklearn.linear_model import Ridge
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler

        base = (make_pipeline(StandardScaler(), Ridge()) if spec.base == "ridge" else
                RandomForestRegressor(n_estimators=100, max_features="sqrt", n_jobs=1))
        return PerTaskRegressor(base, window=_default_params()["window"])
    strategy_class = STRATEGIES[spec.strategy]
    strategy_params = {}
    if config.dynamics_epochs is not None and "dynamics_epochs" in strategy_class().get_params():
        strategy_params["dynamics_epochs"] = config.dynamics_epochs
    # Every claim scores with the true task: no mode recogniser to train (it draws from
    # its own random stream, so the regression is the same without it).
    params = {"head": spec.head, "recognizer": None}
    if config.max_epochs is not None:
        params.update(max_epochs=config.max_epochs, min_steps=0)
    return TaskIncrementalRegressor(strategy=strategy_class(**strategy_params), **params)


# --------------------------------------------------------------------------- the claims


@dataclass(frozen=True)
class _Claim:
    number: int
    key: str
    title: str
    paper_ref: str
    paper_says: str
    models: tuple = ()  # models this claim adds to those of the claims before it


CLAIMS = (
    _Claim(1, "ablation", "Ablation: joint vs task-incremental, shared vs task heads, "
           "conventional vs prospective rehearsal", "Table 1A–B; appendix Fig. 9B",
           "Prospective rehearsal scores above conventional rehearsal (the validation "
           "samples themselves, same amount of data) with a shared head and with task "
           "heads, in joint multitask learning (Table 1A) and in task-incremental learning "
           "(Table 1B); task heads score above a shared head whatever the rehearsal; the "
           "task-incremental results mirror the joint ones (e.g. ENABL3S level walking, "
           "task heads: joint 0.90 → 0.92, incremental 0.88 → 0.91 from conventional to "
           "prospective). Fig. 9B marks the head and rehearsal differences significant "
           "(Wilcoxon, Bonferroni).",
           ("replay", "prospective", "replay, shared head", "prospective, shared head",
            "joint replay", "joint prospective", "joint replay, shared head",
            "joint prospective, shared head")),
    _Claim(2, "strategies", "Prospective rehearsal against other continual-learning "
           "strategies", "Table 1C",
           "With the same rehearsal budget, prospective rehearsal is best or tied on every "
           "task of the three datasets against SI, EWC, PNN, GEM and experience replay "
           "(ER); e.g. ENABL3S level walking 0.91 against ER 0.88, PNN 0.90, GEM 0.76, EWC "
           "0.13, SI 0.06. The paper reports all of these as statistically significant.",
           ("none", "EWC", "SI", "PNN", "GEM")),
    _Claim(3, "augmentation", "Prospective rehearsal against noise augmentation",
           "Table 1D",
           "Rehearsal augmented with Gaussian-noise copies scores below prospective "
           "rehearsal on every task (ENABL3S 0.88–0.94 against 0.91–0.97), same budget. The "
           "matched-noise control (noise as large as imagined − original, per feature) is "
           "ours: it asks whether the imagined samples help beyond their size.",
           ("Gaussian noise", "matched noise")),
    _Claim(4, "forgetting", "Forgetting: backward transfer and forgetting ratio",
           "Appendix Tables 3–7, Fig. 9A",
           "Without replay the old tasks' error grows about tenfold (Table 3: RMSE 0.05 → "
           "0.45–0.52); with replay a shared head still forgets a little (Table 4), task "
           "heads hardly at all (Table 5). BWT(t) is −0.04 to −0.10 without replay, "
           "−0.004 to −0.014 with replay and a shared head, −0.001 to −0.003 with replay "
           "and task heads (Table 6); forgetting ratios 2.0–2.6, 0.16–0.42 and −0.02–0.16 "
           "(Table 7)."),
    _Claim(5, "shift", "Distribution shift: benefit against train/test JS distance",
           "Fig. 3 (and appendix Fig. 8)",
           "The R² advantage of prospective over conventional rehearsal grows with the "
           "Jensen–Shannon distance between a task's training and test inputs: a positive "
           "linear trend across tasks (Embry data)."),
    _Claim(6, "robustness", "Robustness to FGSM attacks and to input noise",
           "Fig. 4A and 4C",
           "Prospective rehearsal keeps a higher R² than conventional rehearsal at every "
           "FGSM strength τ, with a gap that widens as τ grows (reported significant), and "
           "at every level L of white Gaussian input noise (five ENABL3S tasks)."),
    _Claim(7, "probes", "Task information in the backbone features (probes)", "Fig. 4B",
           "Linear and MLP probes of the shared backbone's features classify the "
           "locomotion task significantly better after prospective than after "
           "conventional rehearsal."),
    _Claim(8, "lyapunov", "Stability of the predicted trajectories (Lyapunov exponents)",
           "Fig. 5 (right)",
           "The first two Lyapunov exponents (Eckmann method) of exoskeleton foot "
           "trajectories are lower — more stable — with prospective than with conventional "
           "rehearsal (median lines)."),
    _Claim(9, "closed_loop", "Closed loop: the model's predictions drive its own sensors",
           "Method (theorem on compounding errors); Fig. 5 pilot",
           "Errors of f can compound through the dynamics (deviation up to C^(k−1)); "
           "prospective rehearsal is meant to make f robust to its own errors. The paper "
           "tests this only in an exoskeleton pilot (participants' reports, Lyapunov "
           "exponents); we test it on simulated interactions: closed-loop R² of every "
           "prospective variant against replay and against its matched-noise control.",
           ("__closed_loop__",)),
    _Claim(10, "floor", "The classic floor: per-task Ridge and random forest",
           "Appendix Table 2 (nearest published)",
           "The paper's classic-baseline comparison (linear models, SVR, random forest, …) "
           "is commented out of its source; the nearest published claim is Table 2, where "
           "linear and MLP backbones trail the TCN badly (Embry 0.04–0.56 against "
           "0.91–0.99). We ask whether the continual model beats a Ridge and a random "
           "forest trained separately per task on the same causal windows (which never "
           "forget).", ("ridge", "random forest")),
)
CLAIM = {claim.key: claim for claim in CLAIMS}

#: What the paper claims that no section tests, and why.
NOT_TESTED = (
    "The paper's datasets (ENABL3S, Embry et al. 2018, the authors' transtibial amputee "
    "recordings) are not available here; every claim is tested on the datasets this report "
    "lists instead, so agreement is about the method, not about the paper's numbers.",
    "The exoskeleton pilot (Fig. 5 left, appendix Figs. 10–11): participants' reports and "
    "trunk posture need a device and people. Section 8 computes the same Lyapunov "
    "exponents on open-loop predictions of recordings, section 9 simulates the loop.",
    "The backbone comparison (appendix Table 2: linear, MLP, LSTM, transformer, TCN at "
    "equal parameter counts) is not re-run; see benchmarks/backbones/.",
    "The qualitative prediction figures (appendix Figs. 6–8) show example trajectories; "
    "there is nothing to test.",
    "The theorem (Method) is mathematics; section 9 tests its practical consequence.",
    "The paper trains with SGD (lr 1e-4, momentum 0.9) for a fixed number of steps; this "
    "report uses the estimators' defaults so that it tests the package as shipped.",
    "The paper pairs its significance tests over subjects (and tasks); on one-subject "
    "datasets only seeds can be paired here, which measures training randomness, not "
    "sampling of people.",
)


# --------------------------------------------------------------------------- statistics


def decide_verdict(mean_difference, ci_high, p_corrected, min_effect=0.005, alpha=0.05):
    """The report's verdict on one comparison.

    The difference is oriented so that positive is the direction the paper claims.

    Parameters
    ----------
    mean_difference : float
        Mean of the paired differences.
    ci_high : float
        Upper end of the 95 % t-interval of the mean difference (NaN if undefined).
    p_corrected : float
        Bonferroni-corrected Wilcoxon p-value (NaN if undefined).
    min_effect : float, default=0.005
        Smallest effect worth having, in the metric's units.
    alpha : float, default=0.05

    Returns
    -------
    verdict : {"holds", "does not hold", "inconclusive"}

    Examples
    --------
    >>> decide_verdict(0.02, 0.03, 0.01)
    'holds'
    >>> decide_verdict(-0.02, -0.01, 0.01)
    'does not hold'
    >>> decide_verdict(0.001, 0.004, 0.8)   # the data exclude a benefit of 0.005
    'does not hold'
    >>> decide_verdict(0.01, 0.04, 0.3)
    'inconclusive'
    """
    significant = np.isfinite(p_corrected) and p_corrected < alpha
    if significant and mean_difference > 0:
        return "holds"
    if significant and mean_difference < 0:
        return "does not hold"
    if np.isfinite(ci_high) and ci_high < min_effect:
        return "does not hold"
    return "inconclusive"


def paired_comparison(better, worse, *, n_comparisons=1, higher_is_better=True,
                      min_effect=0.005, alpha=0.05):
    """Paired test of the paper's claim "``better`` beats ``worse``", with its verdict.

    Parameters
    ----------
    better, worse : pandas.Series
        Scores indexed by pair (seed, or subject and seed); only common pairs are used.
    n_comparisons : int, default=1
        Bonferroni factor (comparisons in the section).
    higher_is_better : bool, default=True
        False for errors and Lyapunov exponents: the difference is then ``worse - better``.
    min_effect : float, default=0.005
    alpha : float, default=0.05

    Returns
    -------
    row : dict
        ``n``, ``mean_better``, ``mean_worse``, ``mean_diff`` (oriented), ``sd_diff``,
        ``ci_low``, ``ci_high``, ``statistic``, ``p``, ``p_corrected``, ``m``,
        ``min_p_corrected`` (the smallest corrected p ``n`` pairs can give),
        ``effect_size`` (rank-biserial, oriented) and ``verdict``.

    Examples
    --------
    >>> import pandas as pd
    >>> a = pd.Series([0.90, 0.92, 0.91, 0.93, 0.92, 0.94, 0.90, 0.91])
    >>> row = paired_comparison(a, a - 0.02)
    >>> row["verdict"], round(row["mean_diff"], 3), row["n"]
    ('holds', 0.02, 8)
    """
    common = better.index.intersection(worse.index)
    a = better.loc[common].to_numpy(dtype=float)
    b = worse.loc[common].to_numpy(dtype=float)
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = a[keep], b[keep]
    sign = 1.0 if higher_is_better else -1.0
    diff = sign * (a - b)
    n = int(diff.size)
    row = {"n": n, "mean_better": float(np.mean(a)) if n else np.nan,
           "mean_worse": float(np.mean(b)) if n else np.nan,
           "mean_diff": float(np.mean(diff)) if n else np.nan,
           "sd_diff": float(np.std(diff, ddof=1)) if n > 1 else np.nan,
           "ci_low": np.nan, "ci_high": np.nan, "statistic": np.nan, "p": np.nan,
           "p_corrected": np.nan, "m": int(n_comparisons), "effect_size": np.nan,
           "min_p_corrected": min(1.0, n_comparisons * 2.0 / 2.0 ** n) if n else np.nan,
           "min_effect": float(min_effect)}
    if n > 1:
        half = stats.t.ppf(0.975, n - 1) * row["sd_diff"] / np.sqrt(n)
        row["ci_low"], row["ci_high"] = row["mean_diff"] - half, row["mean_diff"] + half
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            warnings.simplefilter("ignore", UserWarning)
            result = compare(sign * a, sign * b, n_comparisons=n_comparisons)
        row.update(statistic=result.statistic, p=result.pvalue,
                   p_corrected=result.pvalue_corrected, effect_size=result.effect_size)
    row["verdict"] = (decide_verdict(row["mean_diff"], row["ci_high"], row["p_corrected"],
                                     min_effect, alpha) if n else "not run")
    return row


#: Columns of a section's comparison table.
COMPARISON_COLUMNS = ["comparison", "better", "worse", "metric", "higher_is_better", "n",
                      "mean_better", "mean_worse", "mean_diff", "sd_diff", "ci_low", "ci_high",
                      "min_effect", "statistic", "p", "p_corrected", "m", "min_p_corrected",
                      "effect_size", "verdict"]


def _no_comparisons():
    return pd.DataFrame(columns=COMPARISON_COLUMNS)


@dataclass
class _Spec:
    """One comparison of a section: "``better`` beats ``worse``" on some score."""

    name: str
    better: object  # pandas.Series of scores by pair, or None when the run is missing
    worse: object
    metric: str = "R²"
    higher_is_better: bool = True
    min_effect: float = 0.005
    better_label: str = ""
    worse_label: str = ""


def _compare_all(specs, alpha=0.05):
    """Comparison table of a section: Bonferroni over the comparisons that could run."""
    ready = [s for s in specs if s.better is not None and s.worse is not None
             and len(s.better.index.intersection(s.worse.index)) > 0]
    m = max(1, len(ready))
    rows = []
    for spec in specs:
        base = {"comparison": spec.name, "better": spec.better_label,
                "worse": spec.worse_label, "metric": spec.metric,
                "higher_is_better": spec.higher_is_better}
        if spec in ready:
            base.update(paired_comparison(spec.better, spec.worse, n_comparisons=m,
                                          higher_is_better=spec.higher_is_better,
                                          min_effect=spec.min_effect, alpha=alpha))
        else:
            base.update({"n": 0, "m": m, "min_effect": spec.min_effect, "verdict": "not run"})
        rows.append(base)
    return pd.DataFrame(rows).reindex(columns=COMPARISON_COLUMNS)


def section_verdict(verdicts):
    """One verdict for a section from its comparisons' verdicts (see ``VERDICT_RULE``).

    Examples
    --------
    >>> section_verdict(["holds", "holds"]), section_verdict(["holds", "does not hold"])
    ('holds', 'does not hold')
    >>> section_verdict(["holds", "inconclusive", "not run"])
    'inconclusive'
    """
    verdicts = [v for v in verdicts if v in VERDICTS]
    if not verdicts:
        return "inconclusive"
    if "does not hold" in verdicts:
        return "does not hold"
    if all(v == "holds" for v in verdicts):
        return "holds"
    return "inconclusive"


# --------------------------------------------------------------------------- sections


@dataclass
class Section:
    """One claim tested on one dataset (or one closed-loop scenario).

    Parameters
    ----------
    number, key, title, paper_ref, paper_says : int, str
        The claim (see ``CLAIMS``): its number in the report, short key, title, the
        paper's figure/table and what the paper reports.
    dataset : str
        Dataset key (or closed-loop scenario).
    dataset_title, licence : str
        For the report.
    status : {"done", "skipped", "failed"}
    reason : str
        Why it was skipped or failed.
    verdict : str
        One of ``VERDICTS`` for a done section, else ``""``.
    pair_unit : str
        What a pair is (seeds, subjects x seeds).
    comparisons : pandas.DataFrame
        One row per comparison (see :func:`paired_comparison`).
    tables : dict of str to pandas.DataFrame
        What was measured (numeric, tidy).
    layouts : dict of str to dict
        How the report pivots a table (``index``, ``columns``, ``mean``, ``sd``).
    figures : list of dict
        ``file`` (relative to the report folder) and ``caption``.
    notes : list of str
    seconds : float
        Wall time from the start of the reproduction to the section's verdict (runs of
        one claim overlap with those of the next, so per-claim run time is in
        ``provenance["claim_run_seconds"]``).
    """

    number: int
    key: str
    title: str
    paper_ref: str
    paper_says: str
    dataset: str
    dataset_title: str = ""
    licence: str = ""
    status: str = "done"
    reason: str = ""
    verdict: str = ""
    pair_unit: str = ""
    comparisons: pd.DataFrame = field(default_factory=_no_comparisons)
    tables: dict = field(default_factory=dict)
    layouts: dict = field(default_factory=dict)
    figures: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    seconds: float = 0.0

    @property
    def counts(self):
        """Number of comparisons per verdict."""
        found = self.comparisons.get("verdict", pd.Series(dtype=str)).tolist()
        return {v: found.count(v) for v in VERDICTS}

    @property
    def anchor(self):
        """HTML id of the section."""
        return f"s{self.number}-" + "".join(c if c.isalnum() else "-" for c in self.dataset)

    def summary_line(self):
        """The one-line verdict of the section."""
        if self.status != "done":
            return f"{self.status}: {self.reason}"
        c = self.counts
        missing = len(self.comparisons) - sum(c.values())
        return (f"{self.verdict} ({c['holds']} hold, {c['does not hold']} do not hold, "
                f"{c['inconclusive']} inconclusive" + (f", {missing} not run" if missing else "")
                + ")")

    def to_dict(self):
        """JSON-ready dict (tables as ``{"columns": [...], "data": [[...]]}``)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)
               if f.name not in ("comparisons", "tables")}
        out["comparisons"] = _frame_to_json(self.comparisons)
        out["tables"] = {name: _frame_to_json(t) for name, t in self.tables.items()}
        return out

    @classmethod
    def from_dict(cls, data):
        """Inverse of :meth:`to_dict`."""
        data = dict(data)
        data["comparisons"] = _frame_from_json(data["comparisons"])
        data["tables"] = {n: _frame_from_json(t) for n, t in data["tables"].items()}
        return cls(**data)


def _frame_to_json(frame):
    """A DataFrame as ``{"columns", "kinds", "data"}`` (kinds: numpy dtype kind letters)."""
    frame = frame.reset_index(drop=True)
    data = [[_json_value(v) for v in row] for row in frame.itertuples(index=False)]
    return {"columns": [str(c) for c in frame.columns],
            "kinds": [frame[c].dtype.kind for c in frame.columns], "data": data}


def _frame_from_json(data):
    """Inverse of :func:`_frame_to_json` (float columns get NaN back for null)."""
    frame = pd.DataFrame(data["data"], columns=data["columns"])
    for column, kind in zip(data["columns"], data.get("kinds", ()), strict=False):
        if kind == "f":
            frame[column] = frame[column].astype(float)
    return frame


def _json_value(value):
    """A JSON-ready copy of ``value`` (NaN becomes null; containers are walked)."""
    if isinstance(value, dict):
        return {str(k): _json_value(v) for k, v in value.items()}
    if value is None or value is pd.NA:
        return None
    if isinstance(value, Path):
        return value.as_posix()
    if isinstance(value, (np.floating, float)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (tuple, list, np.ndarray)):
        return [_json_value(v) for v in value]
    if isinstance(value, (bool, int, str)):
        return value
    return str(value)


def _summary(frame, by, value):
    """Mean, sd and count of ``value`` grouped by ``by`` (sd over pairs)."""
    grouped = frame.groupby(by, sort=False)[value]
    out = grouped.agg(mean="mean", sd="std", n="count").reset_index()
    return out


# --------------------------------------------------------------------------- results


@dataclass
class ReproduceResult:
    """What :func:`reproduce` measured, decided and wrote.

    Parameters
    ----------
    sections : list of Section
        In report order.
    runs : pandas.DataFrame
        One row per run (kind, dataset, stream, model, seed, status, error, seconds).
    config : dict
        The configuration (mode, seeds, budgets, analysis settings).
    provenance : dict
        Code revision, package versions, machine, date, wall times, command line.
    datasets : list of dict
        Per dataset: title, licence, status, reason, tasks and sizes.
    out : pathlib.Path or None
        The report folder.
    data : dict of str to pandas.DataFrame
        The raw records: final and stage-wise scores, analyses, closed-loop rows.
    overview : dict or None
        The overview figure (``file``, ``caption``).

    Examples
    --------
    >>> from skprospective.evaluation import ReproduceResult, reproduce
    >>> result = reproduce("quick", out="report", n_jobs=2)  # doctest: +SKIP
    >>> result.section_verdicts[["section", "dataset", "verdict"]]  # doctest: +SKIP
    >>> result.tables["strategies/opencap/r2_per_task"]  # doctest: +SKIP
    >>> again = ReproduceResult.load("report/results.json")  # doctest: +SKIP
    """

    sections: list
    runs: pd.DataFrame
    config: dict
    provenance: dict
    datasets: list
    out: object = None
    data: dict = field(default_factory=dict)
    overview: object = None

    @property
    def verdicts(self):
        """One row per comparison: claim, dataset, comparison, verdict, effect, p."""
        rows = []
        for s in self.sections:
            if s.status != "done":
                rows.append({"section": s.number, "claim": s.title, "paper": s.paper_ref,
                             "dataset": s.dataset, "comparison": "", "verdict": s.status,
                             "mean_diff": np.nan, "ci_low": np.nan, "ci_high": np.nan,
                             "p_corrected": np.nan, "n": 0})
                continue
            for _, c in s.comparisons.iterrows():
                rows.append({"section": s.number, "claim": s.title, "paper": s.paper_ref,
                             "dataset": s.dataset, "comparison": c["comparison"],
                             "verdict": c["verdict"], "mean_diff": c["mean_diff"],
                             "ci_low": c["ci_low"], "ci_high": c["ci_high"],
                             "p_corrected": c["p_corrected"], "n": c["n"]})
        return pd.DataFrame(rows)

    @property
    def section_verdicts(self):
        """One row per section: number, claim, paper reference, dataset, verdict, counts."""
        return pd.DataFrame([{"section": s.number, "claim": s.title, "paper": s.paper_ref,
                              "dataset": s.dataset, "status": s.status,
                              "verdict": s.verdict or s.status, "summary": s.summary_line(),
                              "seconds": s.seconds} for s in self.sections])

    @property
    def tables(self):
        """Every table, keyed ``"<section key>/<dataset>/<table>"``."""
        return {f"{s.key}/{s.dataset}/{name}": t for s in self.sections
                for name, t in s.tables.items()}

    @property
    def figures(self):
        """Every figure's path, keyed like :attr:`tables`."""
        base = Path(self.out) if self.out is not None else Path(".")
        figures = {f"{s.key}/{s.dataset}/{Path(f['file']).stem}": base / f["file"]
                   for s in self.sections for f in s.figures}
        if self.overview:
            figures["overview"] = base / self.overview["file"]
        return figures

    def to_dict(self):
        """Everything as JSON-ready values: what ``results.json`` holds.

        Returns
        -------
        data : dict
            ``format``, ``config``, ``provenance``, ``datasets``, ``sections`` (each
            section's tables and comparisons as ``{"columns", "kinds", "data"}``),
            ``runs``, ``overview`` and ``data`` (the raw records). NaN becomes ``None``,
            so ``json.dumps(data, allow_nan=False)`` works; :meth:`load` reads it back.

        Examples
        --------
        >>> import json
        >>> import pandas as pd
        >>> empty = ReproduceResult(sections=[], runs=pd.DataFrame(), config={"mode": "quick"},
        ...                         provenance={"wall_seconds": float("nan")}, datasets=[])
        >>> data = empty.to_dict()
        >>> data["format"], data["provenance"]["wall_seconds"]
        (1, None)
        >>> len(json.dumps(data, allow_nan=False)) > 0
        True
        """
        return {"format": 1, "config": _json_value(self.config),
                "provenance": _json_value(self.provenance),
                "datasets": _json_value(self.datasets),
                "sections": [_json_value(s.to_dict()) for s in self.sections],
                "runs": _frame_to_json(self.runs), "overview": self.overview,
                "data": {name: _frame_to_json(f) for name, f in self.data.items()}}

    @classmethod
    def load(cls, path):
        """Read a ``results.json`` back (tables and records as DataFrames).

        Parameters
        ----------
        path : path-like
            The ``results.json`` file, or the report folder holding it.

        Returns
        -------
        result : ReproduceResult
            The sections, runs, configuration, provenance and raw records of the report;
            ``out`` is the folder of ``path``.

        Examples
        --------
        >>> result = ReproduceResult.load("skprospective-report")  # doctest: +SKIP
        >>> result.section_verdicts[["section", "dataset", "verdict"]]  # doctest: +SKIP
        """
        path = Path(path)
        if path.is_dir():
            path = path / "results.json"
        data = json.loads(path.read_text())
        return cls(sections=[Section.from_dict(s) for s in data["sections"]],
                   runs=_frame_from_json(data["runs"]), config=data["config"],
                   provenance=data["provenance"], datasets=data["datasets"],
                   out=path.parent, overview=data.get("overview"),
                   data={n: _frame_from_json(f) for n, f in data.get("data", {}).items()})


# --------------------------------------------------------------------------- data


def _prepare_stream(stream, config):
    """A stream reduced by the configuration: first ``max_tasks`` tasks, every ``step``-th sample."""
    labels = list(stream)[: config.max_tasks] if config.max_tasks else list(stream)
    out = {}
    for label in labels:
        parts = stream[label]
        out[label] = tuple(None if p is None else p[:: config.step] for p in parts)
    return out


def _load_datasets(config, data_dir, mode):
    """Streams of every dataset to run, and the report's dataset records (with skips)."""
    streams, records = {}, []
    candidates = list(dict.fromkeys(("opencap", *config.datasets)))
    extra = [d for d in ("epic5", "epic10", "cmu", "hamner") if d not in candidates]
    for name in candidates + (extra if data_dir is not None else []):
        bench = BENCHMARKS[name]
        record = {"name": name, "title": bench.title, "licence": bench.licence,
                  "per_subject": bench.per_subject, "sampling_rate": bench.sampling_rate,
                  "status": "used", "reason": ""}
        if name not in config.datasets:
            record.update(status="skipped", reason=(
                "not part of --quick (bundled data only); run --full to include it"
                if mode == "quick" and name != "epic10" else
                "the same EPIC recording as epic5 with all 10 speeds; the report runs the "
                "5-speed scenario to bound its time" if name == "epic10" else
                "not selected in this configuration"))
            if bench.folder is not None and data_dir is not None and mode == "quick":
                try:  # sizes only, for the estimate of --full
                    raw = benchmark_streams(name, data_dir)
                    record.update(_full_size(raw))
                except Exception:  # noqa: S110 - a missing dataset has no size to report
                    pass
        elif bench.folder is not None and data_dir is None:
            record.update(status="skipped", reason=(
                f"needs --data-dir (the folder holding {bench.folder}/)"))
        else:
            try:
                raw = benchmark_streams(name, data_dir)
                record.update(_full_size(raw))
                streams[name] = {k: _prepare_stream(v, config) for k, v in raw.items()}
            except Exception as exc:  # a missing or unreadable dataset is reported, not fatal
                record.update(status="skipped", reason=f"{type(exc).__name__}: {exc}")
        if name in streams:
            first = next(iter(streams[name].values()))
            record.update(
                streams=list(streams[name]), tasks=list(first),
                n_features=int(first[next(iter(first))][0].shape[1]),
                n_train=int(sum(len(p[0]) for s in streams[name].values() for p in s.values())),
                n_test=int(sum(len(p[2]) for s in streams[name].values() for p in s.values())))
        records.append(record)
    return streams, records


def _full_size(raw):
    """Training samples (all tasks, full rate) and streams of a scenario, for estimates."""
    return {"full_n_train": int(sum(len(p[0]) for st in raw.values() for p in st.values())),
            "n_streams": len(raw)}


# --------------------------------------------------------------------------- runs


@dataclass(frozen=True)
class _Job:
    kind: str  # "incremental", "classic", "joint" or "closed_loop"
    dataset: str
    stream: str
    model: str
    seed: int


@dataclass(frozen=True)
class _Analyses:
    """The analyses of one fitted model, run in its worker (see ``run_grid(analyse=)``)."""

    noise_levels: tuple
    fgsm_taus: tuple
    n_repeats: int
    probe_cv: int
    tau: float  # sampling interval in seconds, for the Lyapunov exponents

    def __call__(self, result, stream):
        est = result.estimator
        seed = int(est.random_state) if est.random_state is not None else 0
        noise, fgsm, lyap = [], [], []
        features_X, labels, sequences = [], [], []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            for i, (task, parts) in enumerate(stream.items()):
                X_te, y_te, s_te = parts[2], parts[3], parts[5]
                local = seed * 1000 + i  # the same draws for every model of this seed
                frame = noise_sweep({"m": est}, X_te, y_te, self.noise_levels, task=task,
                                    sequence=s_te, n_repeats=self.n_repeats, random_state=local)
                noise.append(frame.drop(columns="estimator").assign(task=task))
                frame = fgsm_sweep({"m": est}, X_te, y_te, self.fgsm_taus, task=task,
                                   sequence=s_te, n_repeats=self.n_repeats, random_state=local)
                fgsm.append(frame.drop(columns="estimator").assign(task=task))
                pred = est.predict(X_te, task=task, sequence=s_te)
                lyap.append({"task": task, "n_samples": len(pred), **_exponents(pred, self.tau)})
                features_X.append(X_te)
                labels += [task] * len(X_te)
                s_te = np.zeros(len(X_te)) if s_te is None else np.asarray(s_te)
                sequences += [f"{task}|{s}" for s in s_te]
            X_all = np.vstack(features_X)
            probes = [{"kind": kind, **probe(est, X_all, np.asarray(labels), kind=kind,
                                             cv=self.probe_cv, sequence=np.asarray(sequences),
                                             random_state=seed)}
                      for kind in ("linear", "mlp")]
        return {"noise": pd.concat(noise, ignore_index=True),
                "fgsm": pd.concat(fgsm, ignore_index=True),
                "lyapunov": pd.DataFrame(lyap), "probes": pd.DataFrame(probes)}


def _exponents(series, tau):
    """λ1 and λ2 of a trajectory; NaN when it is too short or nolds fails."""
    try:
        le = lyapunov_exponents(np.ravel(series), tau=tau)
        return {"lambda_1": float(le[0]), "lambda_2": float(le[1])}
    except (ValueError, np.linalg.LinAlgError, ImportError):
        return {"lambda_1": np.nan, "lambda_2": np.nan}


_SCORE_COLUMNS = ["estimator", "stream", "seed", "stage", "trained_on", "task", "metric",
                  "value", "seen", "fit_seconds", "status", "error"]


def _failed_frame(job, error):
    return pd.DataFrame([{"estimator": job.model, "stream": job.stream, "seed": job.seed,
                          "stage": np.nan, "trained_on": None, "task": None, "metric": None,
                          "value": np.nan, "seen": None, "fit_seconds": np.nan,
                          "status": "failed", "error": error}])


def _joint_run(job, estimator, stream):
    """Joint multitask learning: every task's training part in one ``fit``, each task scored."""
    from ..metrics import nrmse, r2, rmse

    est = clone(estimator).set_params(random_state=job.seed)
    X = np.concatenate([p[0] for p in stream.values()])
    y = np.concatenate([p[1] for p in stream.values()])
    task = np.concatenate([np.full(len(p[0]), k, dtype=object) for k, p in stream.items()])
    sequence = (None if any(p[4] is None for p in stream.values()) else
                np.concatenate([np.asarray([f"{k}|{s}" for s in p[4]], dtype=object)
                                for k, p in stream.items()]))
    start = time.perf_counter()
    est.fit(X, y, task=task, sequence=sequence)
    seconds = time.perf_counter() - start
    rows = []
    for label, (_, _, X_te, y_te, _, s_te) in stream.items():
        pred = est.predict(X_te, task=label, sequence=s_te)
        for metric, fn in (("r2", r2), ("rmse", rmse), ("nrmse", nrmse)):
            rows.append({"estimator": job.model, "stream": job.stream, "seed": job.seed,
                         "stage": 0, "trained_on": "all tasks", "task": label,
                         "metric": metric, "value": fn(y_te, pred), "seen": True,
                         "fit_seconds": seconds, "status": "ok", "error": None})
    return pd.DataFrame(rows, columns=_SCORE_COLUMNS)


def _closed_loop_function():
    """``skprospective.evaluation.closed_loop_study``, or None and why it is missing.

    Looked up on the package at call time (not imported here), so a build without the
    study reports section 9 as skipped instead of failing to import.
    """
    try:
        from .. import evaluation

        return evaluation.closed_loop_study, ""
    except (ImportError, AttributeError) as exc:
        return None, (f"skprospective.evaluation.closed_loop_study is not available "
                      f"({type(exc).__name__}: {exc})")


def _closed_loop_kwargs(config):
    """What the closed-loop jobs pass beyond the contract, and how they split the work.

    ``closed_loop_study(*, seeds, max_epochs, n_jobs, progress)`` is the contract; when the
    function also takes ``sensing`` (and ``models``), each job runs one scenario of one
    seed, and a configuration may restrict both (``--quick`` does).

    Returns
    -------
    scenarios : list
        One entry per job and seed: a sensing scenario, or None (all of them in one call).
    models : dict or None
        The study's models to run (None: its defaults).
    """
    import inspect

    fn, _ = _closed_loop_function()
    if fn is None:
        return [None], None
    params = inspect.signature(fn).parameters
    scenarios = [None]
    if "sensing" in params:
        default = params["sensing"].default
        sensing = config.closed_loop_sensing or (
            default if default is not inspect.Parameter.empty else None)
        scenarios = list(sensing) if sensing else [None]
    models = None
    if config.closed_loop_models and "models" in params:
        from .. import evaluation

        catalogue = getattr(evaluation, "closed_loop_models", None)
        if catalogue is not None:
            models = {k: v for k, v in catalogue().items() if k in config.closed_loop_models}
            if config.dynamics_epochs is not None:  # the reduced budget of the other runs
                models = {k: (name, {**params, "dynamics_epochs": config.dynamics_epochs}
                              if name in ("prospective", "matched_noise") else params)
                          for k, (name, params) in models.items()}
    return scenarios, models


def _closed_loop_run(job, models, max_epochs):
    """One seed (and scenario) of the closed-loop study, on one torch thread."""
    from .._utils import limited_threads

    study, reason = _closed_loop_function()
    if study is None:
        raise ImportError(reason)
    kwargs = {}
    if job.stream != "all scenarios":
        kwargs["sensing"] = (job.stream,)
    if models:
        kwargs["models"] = models
    # The rollouts run the network outside the estimator's own thread limit: on a shared
    # machine torch's default pool made them ~10x slower.
    with limited_threads(1):
        return pd.DataFrame(study(seeds=[job.seed], max_epochs=max_epochs, n_jobs=1,
                                  progress=False, **kwargs))


def _run_job(job, estimator, stream, analyse, max_epochs):
    """One run in a worker; a failure becomes a record, never an exception.

    Returns the job, its score frame, its analyses, the error (or None), the CPU seconds
    of the worker process (every thread) and the wall seconds of the run.
    """
    start, cpu_start = time.perf_counter(), time.process_time()
    analyses = {}
    if job.kind in ("incremental", "classic"):
        frame = run_grid({job.model: estimator}, {job.stream: stream}, seeds=[job.seed],
                         progress=False, scatter=False, analyse=analyse)
        analyses = dict(frame.attrs.get("analyses", {}))
        frame.attrs = {}
        error = frame["error"].dropna()
        error = error.iloc[0] if len(error) else None
    else:
        try:
            if job.kind == "joint":
                frame = _joint_run(job, estimator, stream)
            else:
                frame = _closed_loop_run(job, analyse, max_epochs)
            error = None
        except Exception as exc:  # a failed run is reported with its message
            error = f"{type(exc).__name__}: {exc}"
            frame = _failed_frame(job, error) if job.kind == "joint" else pd.DataFrame()
    return (job, frame, analyses, error, time.process_time() - cpu_start,
            time.perf_counter() - start)


#: Rough relative cost of a run, to start the long ones of a claim first.
_COST = {"PNN": 4, "GEM": 3, "random forest": 3, "joint prospective": 2,
         "joint prospective, shared head": 2, "matched noise": 2, "closed_loop_study": 6}


def _cost(job):
    if job.kind == "incremental" and MODELS[job.model].analyse:
        return 4
    return _COST.get(job.model, 1)


class _Runner:
    """Runs every job on the active joblib backend with one progress bar; calls back as
    soon as all runs of a claim (and of the claims before it) are done."""

    def __init__(self, streams, config, n_jobs, total, progress):
        from tqdm.auto import tqdm

        self.config, self.n_jobs = config, n_jobs
        self.streams = _scattered({(d, s): st for d, group in streams.items()
                                   for s, st in group.items()})
        self.bar = tqdm(total=total, desc="reproduce", unit="run", disable=not progress,
                        dynamic_ncols=True)
        self.progress = progress
        self.scores, self.closed, self.runs = [], [], []
        self.analyses = {}

    def write(self, line):
        if self.progress:
            self.bar.write(line)

    def run(self, plans, on_claim_done):
        """Run the jobs of ``plans`` (claim, jobs) in one pass; ``on_claim_done(claim)``
        in claim order, each as soon as its runs and those of earlier claims finished."""
        jobs, owner = [], {}
        for index, (_, claim_jobs) in enumerate(plans):
            for job in sorted(claim_jobs, key=_cost, reverse=True):
                jobs.append(job)
                owner[job] = index
        remaining = [len(claim_jobs) for _, claim_jobs in plans]
        self.claim_seconds = {claim.key: 0.0 for claim, _ in plans}
        self.claim_cpu_seconds = {claim.key: 0.0 for claim, _ in plans}
        done = 0

        def release():
            nonlocal done
            while done < len(plans) and remaining[done] == 0:
                on_claim_done(plans[done][0])
                done += 1

        release()
        if jobs:
            for output in self._outputs(jobs):
                self._collect(*output)
                index = owner[output[0]]
                remaining[index] -= 1
                self.claim_seconds[plans[index][0].key] += output[-1]
                self.claim_cpu_seconds[plans[index][0].key] += output[-2]
                release()

    def _outputs(self, jobs):
        analyses = {}
        for job in jobs:
            if job.kind == "incremental" and MODELS[job.model].analyse:
                rate = BENCHMARKS[job.dataset].sampling_rate
                analyses[job] = _Analyses(self.config.noise_levels, self.config.fgsm_taus,
                                          self.config.n_repeats, self.config.probe_cv,
                                          tau=self.config.step / rate)
        models = {m: make_model(m, self.config) for m in {j.model for j in jobs}
                  if m in MODELS}
        closed_models = (_closed_loop_kwargs(self.config)[1]
                         if any(j.kind == "closed_loop" for j in jobs) else None)
        calls = (delayed(_run_job)(job, models.get(job.model),
                                   self.streams.get((job.dataset, job.stream)),
                                   closed_models if job.kind == "closed_loop" else
                                   analyses.get(job), self.config.max_epochs)
                 for job in jobs)
        return Parallel(n_jobs=self.n_jobs, return_as="generator_unordered")(calls)

    def _collect(self, job, frame, extra, error, cpu_seconds, seconds):
        self.bar.update(1)
        self.runs.append({"kind": job.kind, "dataset": job.dataset, "stream": job.stream,
                          "model": job.model, "seed": job.seed,
                          "status": "failed" if error else "ok", "error": error,
                          "seconds": seconds, "cpu_seconds": cpu_seconds})
        if error:
            self.write(f"  run failed: {job.model} on {job.stream}, seed {job.seed}: "
                       f"{error}")
        if job.kind == "closed_loop":
            if not error:
                self.closed.append(frame)
            return
        self.scores.append(frame.assign(dataset=job.dataset))
        for name, table in extra.items():
            self.analyses.setdefault(name, []).append(table.assign(dataset=job.dataset))

    def close(self):
        self.bar.close()


# --------------------------------------------------------------------------- evaluation


class _Results:
    """The collected records, with the views the sections need."""

    def __init__(self, runner, streams, records, config):
        self.config = config
        self.streams = streams
        self.records = {r["name"]: r for r in records}
        frames = [f for f in runner.scores if len(f)]
        scores = (pd.concat(frames, ignore_index=True) if frames else
                  pd.DataFrame(columns=[*_SCORE_COLUMNS, "dataset"]))
        self.scores = scores.rename(columns={"estimator": "model"})
        self.analyses = {n: pd.concat(t, ignore_index=True).rename(
            columns={"estimator": "model"}) for n, t in runner.analyses.items()}
        self.closed = (pd.concat(runner.closed, ignore_index=True) if runner.closed
                       else None)
        self.runs = pd.DataFrame(runner.runs, columns=["kind", "dataset", "stream", "model",
                                                       "seed", "status", "error", "seconds",
                                                       "cpu_seconds"])
        ok = self.scores[self.scores["status"] == "ok"]
        last = ok.groupby(["dataset", "model", "stream", "seed"])["stage"].transform("max")
        self.final = ok[ok["stage"] == last]

    def tasks(self, dataset):
        return list(next(iter(self.streams[dataset].values())))

    def per_subject(self, dataset):
        return BENCHMARKS[dataset].per_subject

    def pair_unit(self, dataset):
        if self.per_subject(dataset):
            return (f"subjects × seeds ({len(self.streams[dataset])} subjects × "
                    f"{len(self.config.seeds)} seeds): each pair is one subject's stream at "
                    f"one seed (pairs of the same subject are not independent)")
        return f"seeds ({len(self.config.seeds)}): each pair is one seed"

    @staticmethod
    def pair_key(frame):
        return frame["stream"].astype(str) + "|" + frame["seed"].astype(str)

    def final_scores(self, dataset, metric="r2"):
        part = self.final[(self.final["dataset"] == dataset) & (self.final["metric"] == metric)]
        return part.assign(pair=self.pair_key(part))

    def pairs(self, dataset, model, metric="r2"):
        """Mean over tasks of the final score, per pair; None if the model did not run."""
        part = self.final_scores(dataset, metric)
        part = part[part["model"] == model]
        if part.empty:
            return None
        return part.groupby("pair", sort=False)["value"].mean()

    def task_table(self, dataset, models, metric="r2"):
        """Tidy mean/sd/n over pairs of each model's final score per task (+ mean)."""
        part = self.final_scores(dataset, metric)
        part = part[part["model"].isin(models)]
        if part.empty:
            return pd.DataFrame(columns=["task", "model", "mean", "sd", "n"])
        per_task = part.groupby(["task", "model", "pair"], sort=False)["value"].mean()
        table = _summary(per_task.reset_index(), ["task", "model"], "value")
        means = part.groupby(["model", "pair"], sort=False)["value"].mean().reset_index()
        overall = _summary(means, ["model"], "value").assign(task="mean over tasks")
        table = pd.concat([table, overall], ignore_index=True)
        order = {t: i for i, t in enumerate([*self.tasks(dataset), "mean over tasks"])}
        morder = {m: i for i, m in enumerate(models)}
        table = table.assign(_t=table["task"].map(order), _m=table["model"].map(morder))
        return table.sort_values(["_t", "_m"]).drop(columns=["_t", "_m"]).reset_index(drop=True)

    def matrices(self, dataset, model, metric):
        """Stage x task matrix of every pair of a task-incremental model."""
        ok = self.scores[(self.scores["status"] == "ok") & (self.scores["dataset"] == dataset)
                         & (self.scores["model"] == model) & (self.scores["metric"] == metric)]
        tasks = self.tasks(dataset)
        out = {}
        for (stream, seed), part in ok.groupby(["stream", "seed"], sort=False):
            M = part.pivot_table(index="stage", columns="task", values="value")
            out[f"{stream}|{seed}"] = M.reindex(columns=tasks).to_numpy()
        return out

    def analysis(self, name, dataset):
        frame = self.analyses.get(name)
        if frame is None:
            return None
        part = frame[frame["dataset"] == dataset]
        return part.assign(pair=self.pair_key(part)) if len(part) else None


def _new_section(claim, dataset, results=None, **extra):
    record = results.records.get(dataset, {}) if results is not None else {}
    return Section(number=claim.number, key=claim.key, title=claim.title,
                   paper_ref=claim.paper_ref, paper_says=claim.paper_says, dataset=dataset,
                   dataset_title=record.get("title", ""), licence=record.get("licence", ""),
                   pair_unit=results.pair_unit(dataset) if results is not None and
                   dataset in results.streams else "", **extra)


def _spec(name, results, dataset, better, worse, **kwargs):
    return _Spec(name, results.pairs(dataset, better), results.pairs(dataset, worse),
                 better_label=better, worse_label=worse, **kwargs)


def _ablation(results, dataset, section):
    specs = []
    for training, prefix in (("joint", "joint "), ("task-incremental", "")):
        for head, suffix in (("task heads", ""), ("shared head", ", shared head")):
            specs.append(_spec(f"{training}, {head}: prospective vs conventional", results,
                               dataset, f"{prefix}prospective{suffix}",
                               f"{prefix}replay{suffix}"))
        for rehearsal in ("replay", "prospective"):
            what = "conventional" if rehearsal == "replay" else "prospective"
            specs.append(_spec(f"{training}, {what}: task heads vs shared head", results,
                               dataset, f"{prefix}{rehearsal}",
                               f"{prefix}{rehearsal}, shared head"))
    for rehearsal in ("prospective", "replay"):
        what = "conventional" if rehearsal == "replay" else "prospective"
        for head, suffix in (("task heads", ""), ("shared head", ", shared head")):
            specs.append(_spec(f"joint vs task-incremental: {what}, {head}", results,
                               dataset, f"joint {rehearsal}{suffix}", f"{rehearsal}{suffix}"))
    section.comparisons = _compare_all(specs, results.config.alpha)
    section.tables["r2_per_task"] = results.task_table(dataset, CLAIM["ablation"].models)
    section.layouts["r2_per_task"] = {"index": "task", "columns": "model"}
    section.notes.append("Joint multitask learning fits all tasks at once (each task's "
                         "training part plus the rehearsal drawn from its validation part); "
                         "the paper reads it as the reference the task-incremental runs "
                         "should approach, so 'joint vs task-incremental' is tested as "
                         "joint ≥ task-incremental.")


def _strategies(results, dataset, section):
    others = ("replay", "GEM", "PNN", "EWC", "SI", "none")
    specs = [_spec(f"prospective vs {o}", results, dataset, "prospective", o) for o in others]
    section.comparisons = _compare_all(specs, results.config.alpha)
    section.tables["r2_per_task"] = results.task_table(dataset, ("prospective", *others))
    section.layouts["r2_per_task"] = {"index": "task", "columns": "model"}
    section.notes.append("EWC and SI run at their default penalty weights, which "
                         "docs/strategies.md documents as weak (not tuned here, nor in the "
                         "paper's text).")


def _augmentation(results, dataset, section):
    specs = [_spec("prospective vs Gaussian-noise rehearsal", results, dataset,
                   "prospective", "Gaussian noise"),
             _spec("prospective vs matched-noise control", results, dataset, "prospective",
                   "matched noise")]
    section.comparisons = _compare_all(specs, results.config.alpha)
    section.tables["r2_per_task"] = results.task_table(
        dataset, ("prospective", "Gaussian noise", "matched noise", "replay"))
    section.layouts["r2_per_task"] = {"index": "task", "columns": "model"}


_FORGETTING_MODELS = ("none", "replay", "prospective", "replay, shared head",
                      "prospective, shared head", "EWC", "SI", "GEM", "PNN", "Gaussian noise",
                      "matched noise")


def _forgetting(results, dataset, section):
    from ..metrics import backward_transfer, forgetting_ratio

    tasks = results.tasks(dataset)
    bwt_rows, fr_rows, per_pair = [], [], {}
    for model in _FORGETTING_MODELS:
        mats = results.matrices(dataset, model, "nrmse")
        if not mats:
            continue
        bwt_mean, fr_mean = {}, {}
        for pair, M in mats.items():
            if M.shape[0] != len(tasks) or np.isnan(M).any():
                continue
            bwt, fr = backward_transfer(M), forgetting_ratio(M)
            bwt_mean[pair], fr_mean[pair] = float(np.mean(bwt)), float(np.mean(fr))
            bwt_rows += [{"model": model, "stage": tasks[t + 1], "pair": pair, "value": v}
                         for t, v in enumerate(bwt)]
            fr_rows += [{"model": model, "task": tasks[t], "pair": pair, "value": v}
                        for t, v in enumerate(fr)]
        per_pair[model] = (pd.Series(bwt_mean), pd.Series(fr_mean))
    if not per_pair:
        raise ValueError("no task-incremental run finished on this dataset")

    def get(model, which):
        return per_pair[model][which] if model in per_pair else None

    specs = [
        _Spec("BWT: replay vs none (task heads)", get("replay", 0), get("none", 0),
              metric="BWT (NRMSE)", better_label="replay", worse_label="none"),
        _Spec("BWT: task heads vs shared head (replay)", get("replay", 0),
              get("replay, shared head", 0), metric="BWT (NRMSE)", better_label="replay",
              worse_label="replay, shared head"),
        _Spec("FR: replay vs none (task heads)", get("replay", 1), get("none", 1),
              metric="FR", higher_is_better=False, min_effect=0.01,
              better_label="replay", worse_label="none"),
        _Spec("FR: task heads vs shared head (replay)", get("replay", 1),
              get("replay, shared head", 1), metric="FR", higher_is_better=False,
              min_effect=0.01, better_label="replay", worse_label="replay, shared head"),
    ]
    section.comparisons = _compare_all(specs, results.config.alpha)
    bwt, fr = pd.DataFrame(bwt_rows), pd.DataFrame(fr_rows)
    section.tables["bwt"] = _summary(bwt, ["stage", "model"], "value")
    section.layouts["bwt"] = {"index": "stage", "columns": "model"}
    section.tables["fr"] = _summary(fr, ["task", "model"], "value")
    section.layouts["fr"] = {"index": "task", "columns": "model"}
    means = pd.DataFrame([{"model": m, "pair": p, "BWT": b.get(p), "FR": f.get(p)}
                          for m, (b, f) in per_pair.items() for p in b.index])
    summary = pd.concat([_summary(means, ["model"], "BWT").assign(metric="mean BWT"),
                         _summary(means, ["model"], "FR").assign(metric="mean FR")])
    section.tables["summary"] = summary.reset_index(drop=True)
    section.layouts["summary"] = {"index": "model", "columns": "metric"}
    rows = []
    for model in ("none", "replay", "prospective", "replay, shared head"):
        mats = results.matrices(dataset, model, "r2")
        if not mats:
            continue
        stack = np.stack([M for M in mats.values() if M.shape == (len(tasks), len(tasks))])
        mean = np.nanmean(stack, axis=0)
        rows += [{"model": model, "stage": i, "trained_on": tasks[i], "task": tasks[j],
                  "r2": float(mean[i, j])} for i in range(len(tasks)) for j in range(len(tasks))]
    section.tables["r2_matrix"] = pd.DataFrame(rows)
    section.notes.append("BWT(t) and FR(t) are computed from the NRMSE matrix (RMSE over "
                         "the task's range), as the paper's appendix does from its error "
                         "matrix; BWT is higher-is-better, FR lower-is-better. The smallest "
                         "effect worth having is 0.005 NRMSE for BWT and 0.01 for FR.")


def _shift(results, dataset, section):
    final = results.final_scores(dataset)
    wide = final[final["model"].isin(["prospective", "replay"])].pivot_table(
        index=["stream", "seed", "task"], columns="model", values="value").dropna()
    if not {"prospective", "replay"} <= set(wide.columns) or wide.empty:
        raise ValueError("needs the prospective and replay runs")
    wide = wide.reset_index()
    js = {(s, t): js_distance(parts[0], parts[2])
          for s, stream in results.streams[dataset].items() for t, parts in stream.items()}
    wide["js"] = [js[(s, t)] for s, t in zip(wide["stream"], wide["task"], strict=True)]
    wide["delta"] = wide["prospective"] - wide["replay"]
    points = wide.groupby(["stream", "task"], sort=False).agg(
        js=("js", "first"), delta_mean=("delta", "mean"), delta_sd=("delta", "std"),
        r2_prospective=("prospective", "mean"), r2_replay=("replay", "mean"),
        n=("delta", "count")).reset_index()
    section.tables["shift"] = points
    span = float(points["js"].max() - points["js"].min())
    slopes = {}
    for seed, part in wide.groupby("seed"):
        try:
            slopes[str(seed)] = float(shift_trend(part["js"], part["delta"]).slope)
        except ValueError as exc:
            section.notes.append(f"No trend per seed: {exc}")
            break
    if slopes and span > 0:
        series = pd.Series(slopes)
        min_slope = results.config.min_effect / span
        section.comparisons = _compare_all([_Spec(
            "slope of ΔR² (prospective − replay) on JS distance > 0", series,
            pd.Series(0.0, index=series.index), metric="slope (R² per unit JS)",
            min_effect=min_slope, better_label="trend", worse_label="no trend")],
            results.config.alpha)
        section.tables["slopes"] = pd.DataFrame({"seed": list(slopes),
                                                 "slope": list(slopes.values())})
        section.notes.append(
            f"Pairs: one slope per seed, fitted across the {len(points)} "
            f"{'subject × task' if results.per_subject(dataset) else 'task'} points of that "
            f"seed, tested against 0. The smallest slope worth having changes ΔR² by 0.005 "
            f"over the observed JS range ({span:.3f}): {min_slope:.3g} per unit JS.")
    else:
        section.comparisons = _compare_all([_Spec(
            "slope of ΔR² (prospective − replay) on JS distance > 0", None, None,
            metric="slope")])
        section.notes.append("A trend needs at least 3 tasks with different JS distances.")
    if len(points) >= 3 and span > 0:
        trend = shift_trend(points["js"], points["delta_mean"])
        section.tables["trend"] = pd.DataFrame([{
            "slope": trend.slope, "intercept": trend.intercept, "rvalue": trend.rvalue,
            "pvalue": trend.pvalue, "n_points": len(points)}])
    section.notes.append("JS distance: mean over input channels of the Jensen–Shannon "
                         "distance between each task's training and test inputs (30 shared "
                         "bins, base 2).")


def _robustness(results, dataset, section):
    noise, fgsm = results.analysis("noise", dataset), results.analysis("fgsm", dataset)
    if noise is None or fgsm is None:
        raise ValueError("needs the analyses of the prospective and replay runs")
    fgsm_pairs = fgsm.groupby(["model", "attack", "tau", "pair"], sort=False)["r2"].mean()
    noise_pairs = noise.groupby(["model", "level", "pair"], sort=False)["r2"].mean()
    fgsm_sorted, noise_sorted = fgsm_pairs.sort_index(), noise_pairs.sort_index()
    specs = []

    def series(frame, *key):
        try:
            return frame.loc[key]
        except KeyError:
            return None

    taus = [t for t in results.config.fgsm_taus if t > 0]
    for tau in taus:
        specs.append(_Spec(f"FGSM τ = {tau:g}: prospective vs replay",
                           series(fgsm_sorted, "prospective", "fgsm", tau),
                           series(fgsm_sorted, "replay", "fgsm", tau),
                           better_label="prospective", worse_label="replay"))
    for level in [v for v in results.config.noise_levels if v > 0]:
        specs.append(_Spec(f"noise L = {level:g}: prospective vs replay",
                           series(noise_sorted, "prospective", level),
                           series(noise_sorted, "replay", level),
                           better_label="prospective", worse_label="replay"))
    if len(taus) >= 2:
        gaps = [None, None]
        for i, tau in enumerate((taus[-1], taus[0])):
            p, r = (series(fgsm_sorted, "prospective", "fgsm", tau),
                    series(fgsm_sorted, "replay", "fgsm", tau))
            gaps[i] = None if p is None or r is None else p - r
        specs.append(_Spec(f"FGSM gap widens: gap at τ = {taus[-1]:g} vs τ = {taus[0]:g}",
                           gaps[0], gaps[1], metric="ΔR² (prospective − replay)",
                           better_label=f"gap τ={taus[-1]:g}",
                           worse_label=f"gap τ={taus[0]:g}"))
    section.comparisons = _compare_all(specs, results.config.alpha)
    fgsm_pairs = fgsm_pairs.reset_index()
    noise_pairs = noise_pairs.reset_index()
    section.tables["fgsm_pairs"] = fgsm_pairs
    section.tables["noise_pairs"] = noise_pairs
    section.tables["fgsm"] = _summary(fgsm_pairs.assign(
        curve=fgsm_pairs["model"] + " / " + fgsm_pairs["attack"]), ["tau", "curve"], "r2")
    section.layouts["fgsm"] = {"index": "tau", "columns": "curve"}
    section.tables["noise"] = _summary(noise_pairs, ["level", "model"], "r2")
    section.layouts["noise"] = {"index": "level", "columns": "model"}
    section.notes.append(
        f"Scores are R² on every task's held-out part (mean over tasks and over "
        f"{results.config.n_repeats} noise draws), white-box FGSM on each model's own "
        f"gradient, x' = x + τ·std·sign(∇ₓ SSE); 'random_sign' is the control with random "
        f"signs of the same size. Both models see the same noise draws.")


def _probes(results, dataset, section):
    frame = results.analysis("probes", dataset)
    if frame is None:
        raise ValueError("needs the analyses of the prospective and replay runs")
    by = frame.set_index(["model", "kind", "pair"])["balanced_accuracy"].sort_index()

    def get(model, kind):
        try:
            return by.loc[(model, kind)]
        except KeyError:
            return None

    specs = [_Spec(f"{kind} probe: prospective vs replay", get("prospective", kind),
                   get("replay", kind), metric="balanced accuracy",
                   better_label="prospective", worse_label="replay")
             for kind in ("linear", "mlp")]
    section.comparisons = _compare_all(specs, results.config.alpha)
    long = frame.melt(id_vars=["model", "kind", "pair"],
                      value_vars=["balanced_accuracy", "accuracy"], var_name="score")
    table = _summary(long, ["kind", "score", "model"], "value")
    table["probe"] = table["kind"] + " / " + table["score"]
    section.tables["probes"] = table[["probe", "model", "mean", "sd", "n"]]
    section.layouts["probes"] = {"index": "probe", "columns": "model"}
    chance = float(frame["chance_balanced_accuracy"].iloc[0])
    section.tables["pairs"] = frame[["model", "kind", "pair", "balanced_accuracy",
                                     "accuracy", "chance_balanced_accuracy"]]
    section.notes.append(
        f"Probes classify the task of every held-out sample from the frozen backbone "
        f"features, {results.config.probe_cv} contiguous time blocks per task as folds (no "
        f"shuffling: neighbouring windows are near-duplicates); chance balanced accuracy "
        f"{chance:.3f}. The smallest effect worth having is 0.005 balanced accuracy.")


def _lyapunov(results, dataset, section):
    frame = results.analysis("lyapunov", dataset)
    if frame is None:
        raise ValueError("needs the analyses of the prospective and replay runs")
    tau = results.config.step / BENCHMARKS[dataset].sampling_rate
    truth = []
    for stream, parts_by_task in results.streams[dataset].items():
        for task, parts in parts_by_task.items():
            truth.append({"stream": stream, "task": task, **_exponents(parts[3], tau)})
    truth = pd.DataFrame(truth)
    medians = frame.groupby(["model", "pair"], sort=False)[["lambda_1", "lambda_2"]].median()
    specs = []
    for k in ("lambda_1", "lambda_2"):
        def get(model, k=k):
            try:
                return medians.loc[model][k]
            except KeyError:
                return None
        specs.append(_Spec(f"λ{k[-1]}: prospective lower than replay", get("prospective"),
                           get("replay"), metric=f"λ{k[-1]} (1/s)", higher_is_better=False,
                           min_effect=0.0, better_label="prospective", worse_label="replay"))
    section.comparisons = _compare_all(specs, results.config.alpha)
    long = medians.reset_index().melt(id_vars=["model", "pair"], var_name="exponent")
    truth_long = truth.melt(id_vars=["stream", "task"], var_name="exponent")
    truth_median = truth_long.groupby(["exponent", "stream"])["value"].median().reset_index()
    table = pd.concat([
        _summary(long, ["exponent", "model"], "value"),
        _summary(truth_median.assign(model="ground truth"), ["exponent", "model"], "value")],
        ignore_index=True)
    section.tables["exponents"] = table
    section.layouts["exponents"] = {"index": "exponent", "columns": "model"}
    section.tables["per_task"] = pd.concat([
        frame[["model", "pair", "task", "lambda_1", "lambda_2"]],
        truth.assign(model="ground truth", pair=truth["stream"] + "|truth")[
            ["model", "pair", "task", "lambda_1", "lambda_2"]]], ignore_index=True)
    section.notes.append(
        f"Eckmann method (nolds.lyap_e, embedding 10, matrix 4, 1/s at {1 / tau:g} Hz) on "
        f"each task's held-out predicted trajectory (open loop, the recording's trials "
        f"joined), median over tasks per pair; lower is more stable. Only relative values "
        f"mean anything; no smallest effect is defined, so 'does not hold' needs the "
        f"interval to exclude any benefit (min effect 0).")


def _floor(results, dataset, section):
    specs = [_spec("prospective vs per-task ridge", results, dataset, "prospective", "ridge"),
             _spec("prospective vs per-task random forest", results, dataset, "prospective",
                   "random forest")]
    section.comparisons = _compare_all(specs, results.config.alpha)
    models = ("prospective", "replay", "joint prospective", "none", "ridge", "random forest")
    section.tables["r2_per_task"] = results.task_table(dataset, models)
    section.layouts["r2_per_task"] = {"index": "task", "columns": "model"}
    window = _default_params()["window"]
    section.notes.append(f"Ridge = StandardScaler + Ridge, forest = 100 trees "
                         f"(max_features='sqrt'), one per task on the same causal windows "
                         f"({window} samples) and splits; they never forget and need the "
                         f"task label, like the continual models' task heads.")


_EVALUATORS = {"ablation": _ablation, "strategies": _strategies, "augmentation": _augmentation,
               "forgetting": _forgetting, "shift": _shift, "robustness": _robustness,
               "probes": _probes, "lyapunov": _lyapunov, "floor": _floor}


def closed_loop_sections(frame, *, alpha=0.05, min_effect=0.005):
    """Section 9 from a ``closed_loop_study`` frame: one section per sensing and plant.

    Every prospective variant ("prospective <coupling> H<h>") is compared with replay and
    with its matched-noise control ("matched noise <coupling> H<h>") on the closed-loop
    R², paired over seeds (mean over tasks), Bonferroni over the sub-section.

    Parameters
    ----------
    frame : pandas.DataFrame
        One row per (sensing, plant, model, seed, task) with ``open_r2``, ``closed_r2``,
        ``closed_rmse`` and ``divergence_steps``.
    alpha, min_effect : float

    Returns
    -------
    sections : list of Section

    Examples
    --------
    >>> import pandas as pd
    >>> rows = [{"sensing": "onboard", "plant": "nominal", "model": m, "seed": s,
    ...          "task": "walk", "open_r2": 0.9, "closed_r2": 0.5 + 0.1 * (m != "replay")
    ...          + 0.01 * s, "closed_rmse": 3.0, "divergence_steps": 10}
    ...         for m in ("replay", "prospective kinematic H10",
    ...                   "matched noise kinematic H10") for s in range(8)]
    >>> [s] = closed_loop_sections(pd.DataFrame(rows))
    >>> s.comparisons["verdict"].tolist()
    ['holds', 'does not hold']
    """
    claim = CLAIM["closed_loop"]
    sections = []
    frame = frame.assign(seed=frame["seed"].astype(str))
    for (sensing, plant), part in frame.groupby(["sensing", "plant"], sort=False):
        means = part.groupby(["model", "seed"], sort=False)["closed_r2"].mean()
        models = list(dict.fromkeys(part["model"]))

        def get(model, means=means, models=models):
            return means.loc[model] if model in models else None

        specs = []
        for model in models:
            if not model.startswith("prospective "):
                continue
            control = "matched noise " + model[len("prospective "):]
            specs.append(_Spec(f"{model} vs replay", get(model), get("replay"),
                               metric="closed-loop R²", min_effect=min_effect,
                               better_label=model, worse_label="replay"))
            specs.append(_Spec(f"{model} vs {control}", get(model), get(control),
                               metric="closed-loop R²", min_effect=min_effect,
                               better_label=model, worse_label=control))
        section = Section(number=claim.number, key=claim.key, title=claim.title,
                          paper_ref=claim.paper_ref, paper_says=claim.paper_says,
                          dataset=f"{sensing} sensing, {plant} plant",
                          dataset_title=f"Closed-loop study: {sensing} sensing, {plant} plant",
                          licence=BENCHMARKS["opencap"].licence,
                          pair_unit=f"seeds ({part['seed'].nunique()}): each pair is one "
                                    f"seed's mean over tasks")
        section.comparisons = _compare_all(specs, alpha)
        long = part.melt(id_vars=["model", "seed", "task"],
                         value_vars=["open_r2", "closed_r2", "closed_rmse",
                                     "divergence_steps"], var_name="score")
        per_seed = long.groupby(["score", "model", "seed"], sort=False)["value"].mean()
        section.tables["closed_loop"] = _summary(per_seed.reset_index(), ["score", "model"],
                                                 "value")
        section.layouts["closed_loop"] = {"index": "model", "columns": "score"}
        section.verdict = section_verdict(section.comparisons["verdict"])
        section.notes.append("Bonferroni over the comparisons of this sensing × plant "
                             "sub-section; the smallest effect worth having is 0.005 "
                             "closed-loop R².")
        sections.append(section)
    return sections


# --------------------------------------------------------------------------- provenance


_PACKAGES = ("skprospective", "torch", "skorch", "scikit-learn", "numpy", "scipy", "pandas",
             "matplotlib", "nolds", "joblib", "tqdm", "distributed")


def _versions():
    out = {}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


class _LoadSampler:
    """Samples the 1-minute load average every few seconds while the report runs."""

    def __init__(self, every=5.0):
        self.samples, self.every = [], every
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def _loop(self):
        while not self._stop.is_set():
            try:
                self.samples.append(os.getloadavg()[0])
            except OSError:
                return
            self._stop.wait(self.every)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(timeout=1)

    def summary(self):
        if not self.samples:
            return {}
        return {"mean": float(np.mean(self.samples)), "max": float(np.max(self.samples)),
                "samples": len(self.samples)}


def _estimate_full(results, records, config, n_jobs):
    """Rough wall time of ``--full`` from this run's per-run times (see the report)."""
    defaults = _default_params()
    epoch_factor = (defaults["max_epochs"] / config.max_epochs
                    if config.max_epochs else 1.0)
    runs = results.runs
    ok = runs[(runs["status"] == "ok") & (runs["kind"] != "closed_loop")]
    measured = {r["name"]: r for r in records if r.get("n_train")}
    if ok.empty or not measured:
        return None
    ref = ok["dataset"].value_counts().index[0]
    ref_train = measured[ref]["n_train"] / max(1, len(measured[ref]["streams"]))
    # CPU seconds of each run (one torch thread each), not wall seconds: on a shared
    # machine the wall time of a run grows with the other processes' load.
    column = _time_column(ok)
    per_model = ok[ok["dataset"] == ref].groupby(["kind", "model"])[column].median()
    full_seeds = _MODES["full"]["seeds"]
    total, parts, missing = 0.0, {}, []
    sizes = {r["name"]: r for r in records if r.get("full_n_train")}
    for name in _MODES["full"]["datasets"]:
        record = sizes.get(name)
        if record is None:
            missing.append(name)
            continue
        per_stream = record["full_n_train"] / record["n_streams"] / ref_train
        seconds = sum(t * (1.0 if kind == "classic" else epoch_factor) * per_stream
                      * record["n_streams"] * full_seeds for (kind, _), t in per_model.items())
        parts[name] = seconds
        total += seconds
    closed = _estimate_closed_loop(results, config, epoch_factor, full_seeds)
    if closed:
        parts["closed loop"] = closed
        total += closed
    jobs = max(1, n_jobs or 1)
    return {"core_seconds": total, "wall_seconds": total / jobs, "jobs": jobs,
            "time_column": column,
            "per_part_core_seconds": parts, "reference_dataset": ref,
            "epoch_factor": epoch_factor, "not_included": missing,
            "method": (
                f"median {'CPU ' if column == 'cpu_seconds' else ''}seconds per run of each "
                f"model on {ref} in this run × {epoch_factor:g} "
                f"(default max_epochs {defaults['max_epochs']} / "
                f"{config.max_epochs or defaults['max_epochs']}) for the networks × the "
                f"dataset's training samples per stream at full rate relative to {ref}'s in "
                f"this run × streams × {full_seeds} seeds; the closed-loop study from its "
                f"training and evaluation seconds per model in this run, scaled to its full "
                f"set of models and scenarios; all divided by {jobs} parallel runs (an idle "
                f"machine with {jobs} cores; a shared one takes longer)."
                + (f" Not included (sizes unknown without --data-dir): "
                   f"{', '.join(missing)}." if missing else "")
                + " Early stopping and a quieter machine make it shorter; more tasks per "
                  "stream (GEM, PNN grow with them) and wider inputs (CMU's 171 channels) "
                  "longer.")}


def _time_column(runs):
    """``"cpu_seconds"`` when every run has it, else ``"seconds"`` (older results)."""
    if "cpu_seconds" in runs and runs["cpu_seconds"].notna().all():
        return "cpu_seconds"
    return "seconds"


def _estimate_closed_loop(results, config, epoch_factor, full_seeds):
    """Core-seconds of the full closed-loop study, from this run's closed-loop jobs."""
    runs = results.runs
    jobs = runs[(runs["kind"] == "closed_loop") & (runs["status"] == "ok")]
    frame = results.closed
    if jobs.empty or frame is None or "train_seconds" not in frame:
        return None
    trained = frame.groupby(["sensing", "model", "seed"])["train_seconds"].first()
    column = _time_column(jobs)
    # The study times its training in wall seconds: scale them by the jobs' CPU/wall ratio.
    ratio = (jobs[column].sum() / jobs["seconds"].sum()) if jobs["seconds"].sum() > 0 else 1.0
    per_model = jobs[column].sum() / len(trained)
    train = float(trained.mean()) * ratio
    evaluate = max(0.0, per_model - train)
    try:
        import inspect

        from .. import evaluation

        n_models = len(evaluation.closed_loop_models())
        n_scenarios = len(inspect.signature(evaluation.closed_loop_study)
                          .parameters["sensing"].default)
    except Exception:  # the study's catalogue is optional in the contract
        n_models, n_scenarios = trained.index.get_level_values("model").nunique(), 2
    return n_models * n_scenarios * full_seeds * (train * epoch_factor + evaluate)


# --------------------------------------------------------------------------- reproduce


def _plan(claim, streams, config):
    jobs = []
    models = [m for m in claim.models if m != "__closed_loop__"
              and (config.models is None or m in config.models)]
    for dataset, group in streams.items():
        for model in models:
            kind = MODELS[model].kind
            jobs += [_Job(kind, dataset, s, model, seed) for s in group for seed in config.seeds]
    if "__closed_loop__" in claim.models and config.closed_loop:
        scenarios, _ = _closed_loop_kwargs(config)
        jobs += [_Job("closed_loop", "opencap", scenario or "all scenarios",
                      "closed_loop_study", seed)
                 for seed in config.seeds for scenario in scenarios]
    return jobs


def reproduce(mode="quick", *, data_dir=None, seeds=None, out="skprospective-report",
              n_jobs=None, scheduler=None, progress=True, command=None, config=None):
    """Test every claim of Dey et al. (TMLR 2025) on real data, over seeds; write a report.

    For each claim (Table 1A–D, forgetting, distribution shift, FGSM and noise, probes,
    Lyapunov exponents, the closed loop, the classic floor) and each dataset, the models
    it needs are trained (task by task through :func:`run_grid`, or jointly), the
    comparisons the paper makes are tested with paired Wilcoxon signed-rank tests,
    Bonferroni-corrected over the section, and each gets a verdict — holds, does not
    hold or inconclusive — by the rule in ``VERDICT_RULE``. ``out`` receives
    ``report.html`` (self-contained), ``report.md``, ``figures/*.png`` and
    ``results.json`` (every number; :meth:`ReproduceResult.load` reads it back).

    Parameters
    ----------
    mode : {"quick", "full"}, default="quick"
        ``"quick"``: 3 seeds, the bundled OpenCap data only, one sample in 3 (33 Hz),
        2 epochs per task (5 for the dynamics models), the closed-loop study on onboard
        sensing with replay and the paper's prospective rehearsal (learned g, H = 1)
        beside its matched-noise control; under 10 minutes on 2 cores.
        ``"full"``: 10 seeds, every dataset found in ``data_dir``, the estimators'
        default budgets (hours; the report estimates it from a quick run).
    data_dir : path-like, default=None
        Folder holding the shared datasets (EPIC, CMU, Hamner). A dataset missing from
        it is reported as skipped.
    seeds : int, default=None
        Number of seeds (0 .. seeds-1) instead of the mode's.
    out : path-like, default="skprospective-report"
        Report folder (created; existing report files are overwritten).
    n_jobs : int, default=None
        Parallel runs on the active joblib backend (None: serial; each run uses one
        torch thread).
    scheduler : str, default=None
        Address of a running Dask scheduler: the runs go to its workers.
    progress : bool, default=True
        One tqdm bar over all runs and one line per finished section.
    command : str, default=None
        The command line to record (default: this process's).
    config : dict, default=None
        Private, for tests: overrides of the mode's settings (not a stable interface).

    Returns
    -------
    result : ReproduceResult
        Sections with their tables (DataFrames), comparisons and verdicts, figure paths,
        the runs and the provenance.

    Examples
    --------
    >>> from skprospective.evaluation import reproduce
    >>> result = reproduce("quick", out="report", n_jobs=2)  # doctest: +SKIP
    >>> result.section_verdicts[["section", "dataset", "verdict"]]  # doctest: +SKIP
    """
    from . import _report

    started = time.perf_counter()
    start_date = datetime.now(UTC)
    cfg = _make_config(mode, seeds, config)
    if data_dir is not None and not Path(data_dir).is_dir():
        raise FileNotFoundError(f"--data-dir {data_dir} does not exist or is not a folder.")
    out = Path(out)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    for old in (out / "figures").glob("*.png"):
        old.unlink()
    streams, records = _load_datasets(cfg, data_dir, mode)
    plans = [(claim, _plan(claim, streams, cfg)) for claim in CLAIMS]
    total = sum(len(jobs) for _, jobs in plans)
    client = None
    if scheduler:
        from distributed import Client

        client = Client(scheduler)
        backend = parallel_backend("dask")
        n_jobs = -1 if n_jobs is None else n_jobs
    else:
        backend = nullcontext()
    sections, section_seconds = [], {}
    try:
        with backend, _LoadSampler() as load:
            runner = _Runner(streams, cfg, n_jobs, total, progress)
            if progress:
                runner.write(f"skprospective reproduce --{mode}: {len(cfg.seeds)} seeds, "
                             f"datasets {', '.join(streams) or 'none'}, {total} runs")

            def finish(claim):
                results = _Results(runner, streams, records, cfg)
                new = _evaluate(claim, results, cfg)
                elapsed = time.perf_counter() - started
                for section in new:
                    section.seconds = elapsed
                    _report.add_figures(section, out)
                    runner.write(f"§{section.number} {claim.key} [{section.dataset}]: "
                                 f"{section.summary_line()}  (at {elapsed:.0f} s)")
                section_seconds[claim.key] = elapsed
                sections.extend(new)

            runner.run(plans, finish)
            runner.close()
    finally:
        if client is not None:
            client.close()
    wall = time.perf_counter() - started
    results = _Results(runner, streams, records, cfg)
    provenance = {
        "code_revision": code_revision(),
        "packages": _versions(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "jobs": n_jobs,
        "scheduler": scheduler,
        "threads_per_run": "1 torch thread (the estimators' n_threads='auto')",
        "date": start_date.isoformat(timespec="seconds"),
        "command": command if command is not None else " ".join(sys.argv),
        "wall_seconds": wall,
        "section_seconds": section_seconds,
        "claim_run_seconds": runner.claim_seconds,
        "claim_run_cpu_seconds": runner.claim_cpu_seconds,
        "load_average": {"during": load.summary(),
                         "note": "1-minute load average, including this run's own workers"},
        "full_estimate": _estimate_full(results, records, cfg, n_jobs),
        "run_cpu_seconds": float(results.runs["cpu_seconds"].sum()),
        "run_wall_seconds": float(results.runs["seconds"].sum()),
    }
    config_record = {k: _json_value(v) for k, v in asdict(cfg).items()}
    config_record["defaults"] = {k: _json_value(v) for k, v in _default_params().items()
                                 if isinstance(v, (int, float, str, type(None)))}
    result = ReproduceResult(sections=sections, runs=results.runs, config=config_record,
                             provenance=provenance, datasets=records, out=out,
                             data=_raw_data(results))
    _report.write_report(result, out)
    return result


def _evaluate(claim, results, config):
    """The sections of one claim (one per dataset; section 9 per closed-loop scenario)."""
    if claim.key == "closed_loop":
        return _closed_loop(results, config)
    sections = []
    for name, record in results.records.items():
        section = _new_section(claim, name, results)
        if record["status"] != "used":
            section.status, section.reason = "skipped", record["reason"]
            sections.append(section)
            continue
        try:
            _EVALUATORS[claim.key](results, name, section)
            section.verdict = section_verdict(section.comparisons["verdict"])
            failed = results.runs[(results.runs["dataset"] == name)
                                  & (results.runs["status"] == "failed")]
            if len(failed):
                section.notes.append(f"{len(failed)} run(s) on this dataset failed so far "
                                     f"(see 'Failed runs'); their pairs are left out.")
        except Exception as exc:  # a section that cannot be evaluated is reported as such
            section.status, section.reason = "failed", f"{type(exc).__name__}: {exc}"
            section.verdict = ""
        sections.append(section)
    return sections


def _closed_loop(results, config):
    claim = CLAIM["closed_loop"]
    fn, reason = _closed_loop_function()
    if not config.closed_loop:
        reason = "not run in this configuration"
    if fn is None or not config.closed_loop:
        return [_new_section(claim, "closed loop", status="skipped", reason=reason)]
    if results.closed is None or results.closed.empty:
        errors = results.runs[results.runs["kind"] == "closed_loop"]["error"].dropna()
        why = errors.iloc[0] if len(errors) else "no closed-loop run finished"
        return [_new_section(claim, "closed loop", status="failed", reason=why)]
    try:
        sections = closed_loop_sections(results.closed, alpha=config.alpha,
                                        min_effect=config.min_effect)
    except Exception as exc:
        return [_new_section(claim, "closed loop", status="failed",
                             reason=f"{type(exc).__name__}: {exc}")]
    _, models = _closed_loop_kwargs(config)
    restricted = []
    if config.closed_loop_sensing:
        restricted.append(f"{' and '.join(config.closed_loop_sensing)} sensing only")
    if models:
        restricted.append("models " + ", ".join(models) + " only")
    for section in sections:
        section.notes.append(
            "skprospective.evaluation.closed_loop_study: task-incremental learning on the "
            "bundled OpenCap activities with device-side sensors, each model rolled out "
            "closed loop through the nominal plant (the kinematic coupling) and a mismatched "
            f"one, at the budget of this report (max_epochs {config.max_epochs or 'default'})."
            + (f" This configuration ran {'; '.join(restricted)} (the study's full set runs "
               f"with --full)." if restricted else ""))
    return sections


def _raw_data(results):
    data = {"final_scores": results.final.drop(columns=["error", "status"], errors="ignore"),
            "scores": results.scores[results.scores["status"] == "ok"].drop(
                columns=["error", "status"])}
    for name, frame in results.analyses.items():
        data[f"analysis_{name}"] = frame
    if results.closed is not None:
        data["closed_loop"] = results.closed
    return data

