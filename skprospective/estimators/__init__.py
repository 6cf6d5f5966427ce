"""The scikit-learn estimators, the per-task classic baseline, and saving/loading them."""

from ._engine import TrainingDivergedError
from ._per_task import PerTaskRegressor
from ._persistence import load_model, save_model
from ._prospective import ProspectiveRehearsalRegressor
from ._task_incremental import TaskIncrementalRegressor

__all__ = [
    "PerTaskRegressor",
    "ProspectiveRehearsalRegressor",
    "TaskIncrementalRegressor",
    "TrainingDivergedError",
    "load_model",
    "save_model",
]
