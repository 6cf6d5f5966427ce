"""On real gait data, rehearsal forgets less than learning each task alone.

Bundled OpenCap activities (one subject): the right knee angle from a transfemoral
user's residual body, four activities learned one after another (fixed seed).
"""

import numpy as np
import pytest

from skprospective import ProspectiveRehearsalRegressor, TaskIncrementalRegressor
from skprospective.datasets import load_opencap_activities, residual_limb
from skprospective.evaluation import task_incremental
from skprospective.strategies import FineTuning, Replay

ORDER = ["walking", "sit_to_stand", "squat", "drop_jump"]
# Scored with the true task: no mode recogniser to train.
COMMON = dict(window=16, max_epochs=10, min_steps=0, random_state=0,
              recognizer=None)


@pytest.fixture(scope="module")
def stream():
    b = residual_limb(load_opencap_activities(tasks="coarse", target="knee_angle_r"),
                      target="knee_angle_r", level="transfemoral")
    X, y = b.data.to_numpy(), np.asarray(b.target, dtype=float)
    task, seq = np.asarray(b.task), np.asarray(b.sequence)
    out = {}
    for label in ORDER:
        rows = np.flatnonzero(task == label)[::2]
        cut = int(0.7 * len(rows))
        out[label] = (X[rows[:cut]], y[rows[:cut]], X[rows[cut:]], y[rows[cut:]],
                      seq[rows[:cut]], seq[rows[cut:]])
    return out


@pytest.fixture(scope="module")
def results(stream):
    estimators = {
        "none": TaskIncrementalRegressor(strategy=FineTuning(), **COMMON),
        "replay": TaskIncrementalRegressor(strategy=Replay(), **COMMON),
        "prospective": ProspectiveRehearsalRegressor(dynamics_epochs=10, **COMMON),
    }
    return {name: task_incremental(est, stream) for name, est in estimators.items()}


def test_without_rehearsal_old_tasks_are_forgotten(results):
    none = results["none"]
    assert np.mean(none.forgetting) > 1.0  # the old tasks' RMSE more than doubles on average


@pytest.mark.parametrize("strategy", ["replay", "prospective"])
def test_rehearsal_forgets_less_than_none(results, strategy):
    none, other = results["none"], results[strategy]
    assert np.mean(other.forgetting) < 0.5 * np.mean(none.forgetting)
    old = slice(0, len(ORDER) - 1)
    assert other.final["r2"].to_numpy()[old].mean() > none.final["r2"].to_numpy()[old].mean() + 0.1
    assert (other.bwt > none.bwt).all()
