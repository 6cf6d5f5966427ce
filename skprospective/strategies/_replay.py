"""Conventional rehearsal (experience replay): original windows of earlier tasks."""

from ._base import Strategy


class Replay(Strategy):
    """Experience replay from the task-balanced reservoir of kept windows.

    The rehearsal samples of every earlier task (``rehearsal_size // n_tasks`` each)
    are added to the training batches of the new task: the paper's "conventional
    rehearsal" (ER, Dey et al., TMLR 2025, Table 1).

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import TaskIncrementalRegressor
    >>> from skprospective.strategies import Replay
    >>> X = np.random.default_rng(0).normal(size=(200, 2)); y = X[:, 0]
    >>> est = TaskIncrementalRegressor(strategy=Replay(), rehearsal_size=40, window=4,
    ...                                max_epochs=1, random_state=0)
    >>> est = est.partial_fit(X[:100], y[:100], task="a").partial_fit(X[100:], y[100:], task="b")
    >>> {label: len(w) for label, (w, t) in est.rehearsal_samples_.items()}
    {'a': 20, 'b': 20}
    """

    uses_rehearsal = True
