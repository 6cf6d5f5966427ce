"""Small helpers shared by several subpackages (private: not part of the public API)."""

import contextlib
import functools

import numpy as np


def as_label(value):
    """A task label as a plain, hashable Python value (numpy scalars unwrapped)."""
    return value.item() if isinstance(value, np.generic) else value


def ordered_unique(labels):
    """Unique labels in order of first appearance.

    Examples
    --------
    >>> ordered_unique(["b", "a", "b", "c"])
    ['b', 'a', 'c']
    """
    seen = {}
    for label in labels:
        seen.setdefault(label, None)
    return list(seen)


def safe_scale(std):
    """``std`` with (near-)zero entries replaced by 1, so dividing by it is safe.

    Examples
    --------
    >>> safe_scale(np.array([2.0, 0.0])).tolist()
    [2.0, 1.0]
    """
    return np.where(std > 1e-12, std, 1.0)


def predict_with_metadata(estimator, X, task=None, sequence=None):
    """``estimator.predict(X)``, passing ``task`` and ``sequence`` only when they are given.

    Plain scikit-learn regressors take neither; the task-incremental estimators need
    ``task`` to choose a head.
    """
    kwargs = {k: v for k, v in (("task", task), ("sequence", sequence)) if v is not None}
    return np.asarray(estimator.predict(X, **kwargs), dtype=np.float64)


@functools.cache
def _threadpools():
    # Created on first use, after torch has loaded its OpenMP runtime, so that it is seen.
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def resolve_threads(n_threads):
    """The thread count an ``n_threads`` parameter means (None: leave the process alone).

    ``"auto"`` is one thread: the networks here are small, two threads made a default
    TCN training only slightly faster alone and three times slower beside one other busy
    process on two cores (``benchmarks/scale/results.md``).
    """
    return 1 if n_threads == "auto" else n_threads


@contextlib.contextmanager
def limited_threads(n_threads):
    """Run torch's intra-op pool and the BLAS/OpenMP pools on ``n_threads`` threads.

    The caller's settings are restored afterwards. ``None`` changes nothing.

    Examples
    --------
    >>> import torch
    >>> before = torch.get_num_threads()
    >>> with limited_threads(1):
    ...     torch.get_num_threads()
    1
    >>> torch.get_num_threads() == before
    True
    """
    n_threads = resolve_threads(n_threads)
    if n_threads is None:
        yield
        return
    import torch

    previous = torch.get_num_threads()
    with _threadpools().limit(limits=int(n_threads)):
        torch.set_num_threads(int(n_threads))
        try:
            yield
        finally:
            torch.set_num_threads(previous)
