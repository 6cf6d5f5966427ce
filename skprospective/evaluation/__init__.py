"""Evaluation: continual-learning protocols, robustness (noise, FGSM), distribution shift,
probes, gait stability, statistics and plots."""

from ._closed_loop import DEFAULT_MISMATCH, closed_loop_models, closed_loop_study
from ._fgsm import FGSM
from ._grid import run_grid
from ._plots import plot_stage_curves, plot_task_matrix
from ._probes import contiguous_folds, probe
from ._protocols import ContinualResult, split_task, task_holdout_split, task_incremental
from ._reproduce import ReproduceResult, reproduce
from ._robustness import fgsm_sweep, noise_sweep, plot_robustness
from ._scenarios import BENCHMARKS, Benchmark, benchmark_streams, task_stream
from ._shift import js_distance, plot_shift_trend, shift_trend
from ._stability import lyapunov_exponents, stability_table
from ._statistics import Comparison, compare, compare_many, stars
from ._task_free import mode_metrics, steady_state_mask, stitch_stream, task_free_evaluation

__all__ = [
    "BENCHMARKS",
    "DEFAULT_MISMATCH",
    "FGSM",
    "Benchmark",
    "Comparison",
    "ContinualResult",
    "ReproduceResult",
    "benchmark_streams",
    "closed_loop_models",
    "closed_loop_study",
    "compare",
    "compare_many",
    "contiguous_folds",
    "fgsm_sweep",
    "js_distance",
    "lyapunov_exponents",
    "mode_metrics",
    "noise_sweep",
    "plot_robustness",
    "plot_shift_trend",
    "plot_stage_curves",
    "plot_task_matrix",
    "probe",
    "reproduce",
    "run_grid",
    "shift_trend",
    "split_task",
    "stability_table",
    "stars",
    "steady_state_mask",
    "stitch_stream",
    "task_holdout_split",
    "task_free_evaluation",
    "task_incremental",
    "task_stream",
]
