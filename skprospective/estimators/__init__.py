"""The scikit-learn estimators, and saving/loading them without pickle."""

from ._engine import TrainingDivergedError
from ._persistence import load_model, save_model
from ._prospective import ProspectiveRehearsalRegressor
from ._task_incremental import TaskIncrementalRegressor

__all__ = [
    "ProspectiveRehearsalRegressor",
    "TaskIncrementalRegressor",
    "TrainingDivergedError",
    "load_model",
    "save_model",
]
