"""The scikit-learn estimators, their seed ensemble, the per-task classic baseline, and
saving/loading them."""

from ._engine import TrainingDivergedError
from ._ensemble import SeedEnsembleRegressor
from ._per_task import PerTaskRegressor
from ._persistence import load_model, save_model
from ._prospective import ProspectiveRehearsalRegressor
from ._task_incremental import TaskIncrementalRegressor

__all__ = [
    "PerTaskRegressor",
    "ProspectiveRehearsalRegressor",
    "SeedEnsembleRegressor",
    "TaskIncrementalRegressor",
    "TrainingDivergedError",
    "load_model",
    "save_model",
]
