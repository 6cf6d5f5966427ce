"""Evaluation: continual-learning protocols, closed-loop rollouts, robustness sweeps, distribution shift, probes, gait stability, statistics."""

from ..simulation import ClosedLoopResult, KinematicCoupling, LearnedCoupling, closed_loop
from .plots import plot_stage_curves, plot_task_matrix
from .probes import contiguous_folds, probe
from .protocols import ContinualResult, split_task, task_holdout_split, task_incremental
from .robustness import fgsm_sweep, noise_sweep, plot_robustness
from .shift import js_distance, plot_shift_trend, shift_trend
from .stability import lyapunov_exponents, stability_table
from .statistics import Comparison, compare, compare_many, stars

__all__ = [
    "ClosedLoopResult",
    "KinematicCoupling",
    "LearnedCoupling",
    "closed_loop",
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
