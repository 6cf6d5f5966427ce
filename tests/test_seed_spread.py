"""At the defaults, the model learned from a task stream hardly depends on ``random_state``.

Bundled OpenCap activities (one subject, the benchmark's split): four activities of very
different length (284 to 3425 training samples) learned in sequence with replay at a small
budget (10 epochs, no minimum of steps), scored on every task's held-out end after the
last one.

The bound comes from ``benchmarks/seed_spread/`` (``run.py``, ``results.md``): at this
budget the standard deviation of the mean R² over seeds is about 0.02 at the defaults (with
or without the weight decay), and 0.07 with both defaults this project changed at this
budget undone (the paper's pool ``"validation"`` and no weight decay). A bound of 0.04 sits
about twice above the first and half below the second, so the test fails on the old
defaults (the strict ``xfail``). Scores depend on the thread count too (``n_threads="auto"``
is 1).
"""

import numpy as np
import pytest

from skprospective import TaskIncrementalRegressor
from skprospective.evaluation import benchmark_streams, task_incremental

TASKS = ["walking", "walking_trunk_sway", "sit_to_stand", "drop_jump"]
SEEDS = (0, 1, 2)
SPREAD_BOUND = 0.04


@pytest.fixture(scope="module")
def stream():
    full = benchmark_streams("opencap")["opencap"]
    return {task: full[task] for task in TASKS}


def mean_r2(stream, seed, **params):
    # Scored with the true task: the spread of the regressor, not of a recogniser.
    estimator = TaskIncrementalRegressor(strategy="replay", max_epochs=10, min_steps=0,
                                         recognizer=None, random_state=seed, **params)
    return task_incremental(estimator, stream).final["r2"].to_numpy().mean()


@pytest.mark.parametrize("params", [
    pytest.param({}, id="defaults"),
    pytest.param({"rehearsal_pool": "validation", "weight_decay": 0.0}, id="old-defaults",
                 marks=pytest.mark.xfail(strict=True, reason="the spread the defaults fixed")),
])
def test_mean_r2_spread_over_seeds_is_small(stream, params):
    scores = np.array([mean_r2(stream, seed, **params) for seed in SEEDS])
    assert np.all(np.isfinite(scores))
    assert scores.std(ddof=1) < SPREAD_BOUND, scores
