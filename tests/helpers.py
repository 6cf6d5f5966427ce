"""Data and budgets shared by the test modules (the fixtures built on them are in conftest.py).

Every fast budget comes from the classes' own ``_get_test_params()``; a test that needs
something else says so with an explicit override.
"""

import numpy as np
import torch

from skprospective import ProspectiveRehearsalRegressor, TaskIncrementalRegressor
from skprospective.datasets import make_gait_tasks
from skprospective.strategies import STRATEGIES


def make_gait():
    """Three synthetic gait tasks (labelled synthetic), two trials each: X, y, task, sequence."""
    bunch = make_gait_tasks(n_tasks=3, n_samples=240, random_state=0)
    X = bunch.data.to_numpy()
    y = np.asarray(bunch.target, dtype=float).ravel()
    return X, y, np.asarray(bunch.task), np.asarray(bunch.sequence)


def task_parts(gait):
    """label -> (X, y, sequence) in the order the tasks appear."""
    X, y, task, sequence = gait
    return {label: (X[task == label], y[task == label], sequence[task == label])
            for label in dict.fromkeys(task)}


def learn(est, gait, n_tasks=None, start=0):
    """partial_fit tasks ``start, ..., n_tasks - 1`` of ``gait`` in order (default: all)."""
    for i, (label, (X, y, s)) in enumerate(task_parts(gait).items()):
        if i < start:
            continue
        if n_tasks is not None and i >= n_tasks:
            break
        est.partial_fit(X, y, task=label, sequence=s)
    return est


def fast_strategy(strategy, **params):
    """A strategy object (class or short name) with its test parameters, then ``params``."""
    cls = STRATEGIES[strategy] if isinstance(strategy, str) else strategy
    return cls(**{**cls._get_test_params(), **params})


def incremental(parameter_set="default", **params):
    """TaskIncrementalRegressor with its test parameters, then ``params``."""
    return TaskIncrementalRegressor(
        **{**TaskIncrementalRegressor._get_test_params(parameter_set), **params})


def prospective(parameter_set="default", **params):
    """ProspectiveRehearsalRegressor with its test parameters, then ``params``."""
    return ProspectiveRehearsalRegressor(
        **{**ProspectiveRehearsalRegressor._get_test_params(parameter_set), **params})


def assert_same_state(a, b):
    """Nested dicts/lists/tuples of tensors and plain values, compared exactly."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys()
        for key in a:
            assert_same_state(a[key], b[key])
    elif isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b)
        for x, y in zip(a, b):
            assert_same_state(x, y)
    elif isinstance(a, torch.Tensor):
        assert torch.equal(a, b)
    else:
        assert a == b
