"""skprospective: continual learning of bionic-limb behaviour models with prospective rehearsal.

The estimators follow scikit-learn; the method is multitask prospective rehearsal
(Dey et al., TMLR 2025).
"""

from .estimators import (
    ProspectiveRehearsalRegressor,
    SeedEnsembleRegressor,
    TaskIncrementalRegressor,
    TrainingDivergedError,
    load_model,
    save_model,
)

#: The installed version of skprospective.
__version__ = "0.1.0.dev0"

__all__ = [
    "ProspectiveRehearsalRegressor",
    "SeedEnsembleRegressor",
    "TaskIncrementalRegressor",
    "TrainingDivergedError",
    "__version__",
    "load_model",
    "save_model",
]
