"""Evaluation: continual-learning protocols, robustness (noise, FGSM), distribution shift,
probes, gait stability, statistics and plots."""

from ._fgsm import FGSM
from ._plots import plot_stage_curves, plot_task_matrix
from ._probes import contiguous_folds, probe
from ._protocols import ContinualResult, split_task, task_holdout_split, task_incremental
from ._robustness import fgsm_sweep, noise_sweep, plot_robustness
from ._shift import js_distance, plot_shift_trend, shift_trend
from ._stability import lyapunov_exponents, stability_table
from ._statistics import Comparison, compare, compare_many, stars

__all__ = [
    "FGSM",
    "Comparison",
    "ContinualResult",
    "compare",
    "compare_many",
    "contiguous_folds",
    "fgsm_sweep",
    "js_distance",
    "lyapunov_exponents",
    "noise_sweep",
    "plot_robustness",
    "plot_shift_trend",
    "plot_stage_curves",
    "plot_task_matrix",
    "probe",
    "shift_trend",
    "split_task",
    "stability_table",
    "stars",
    "task_holdout_split",
    "task_incremental",
]
