import numpy as np
import pytest

from tests.helpers import incremental


def two_task_sines(n_per_task=300, seed=0):
    """Two locomotion-like 'tasks' (cadence and amplitude differ); synthetic."""
    rng = np.random.RandomState(seed)
    X, y, task = [], [], []
    for label, (freq, amp) in enumerate([(0.8, 1.0), (1.6, 2.0)]):
        t = np.arange(n_per_task) / 100
        phase = 2 * np.pi * freq * t
        X.append(np.c_[amp * np.sin(phase), amp * np.cos(phase), 0.2 * rng.normal(size=t.size)])
        y.append(amp * np.sin(phase + 0.5))
        task.append(np.full(t.size, label))
    return np.vstack(X), np.concatenate(y), np.concatenate(task)


@pytest.fixture(scope="session")
def fitted_deep():
    """A real, tiny TaskIncrementalRegressor learned on two tasks one after another."""
    X, y, task = two_task_sines()
    est = incremental(max_epochs=3)
    for label in (0, 1):
        est.partial_fit(X[task == label], y[task == label], task=label)
    return est, X, y, task
