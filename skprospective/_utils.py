"""Small helpers shared by several subpackages (private: not part of the public API)."""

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
