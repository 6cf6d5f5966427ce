"""Continual-learning protocols: feed tasks one by one and evaluate every task after each."""

import inspect
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from sklearn.base import clone

from .._utils import ordered_unique
from ..metrics import backward_transfer, forgetting_ratio, nrmse, r2, rmse

METRICS = {"r2": r2, "rmse": rmse, "nrmse": nrmse}


@dataclass
class ContinualResult:
    """Stage x task score matrices of one task-incremental run.

    Returned by :func:`task_incremental`; the parameters are kept as attributes of the
    same names.

    Parameters
    ----------
    tasks : list
        Task labels in the order learned; stage ``i`` is "after learning ``tasks[i]``".
    matrices : dict of str to ndarray of shape (n_stages, n_tasks)
        ``matrices["r2"][i, j]``: R² on task ``j``'s test data after stage ``i``
        (also ``"rmse"`` and ``"nrmse"``); tasks not yet learned are evaluated too,
        with the head of the latest task for task-headed models.
    fit_seconds : list of float
        Training time of each stage.
    estimator : object
        The estimator after the last stage.
    """

    tasks: list
    matrices: dict
    fit_seconds: list
    estimator: object = field(repr=False)

    @property
    def final(self):
        """Scores on every task after the last stage, as a DataFrame (task x metric)."""
        return pd.DataFrame({m: M[-1] for m, M in self.matrices.items()}, index=self.tasks)

    @property
    def bwt(self):
        """Backward transfer BWT(t), t = 2..T, from the RMSE matrix (in target units)."""
        return self.backward_transfer("rmse")

    @property
    def forgetting(self):
        """Forgetting ratio FR(t), t = 1..T-1, from the RMSE matrix."""
        return self.forgetting_ratio("rmse")

    def backward_transfer(self, metric="rmse"):
        """BWT(t), t = 2..T, from the ``"rmse"`` or ``"nrmse"`` matrix.

        The paper's ε is a prediction error and its appendix tables are RMSE, hence the
        default; ``"nrmse"`` makes BWT unitless (comparable across joints and datasets).

        Parameters
        ----------
        metric : {"rmse", "nrmse"}, default="rmse"
            The error matrix to use (R² is a score, not an error).

        Returns
        -------
        bwt : ndarray of shape (n_tasks - 1,)
            See :func:`skprospective.metrics.backward_transfer`.
        """
        return backward_transfer(self._error_matrix(metric))

    def forgetting_ratio(self, metric="rmse"):
        """FR(t), t = 1..T-1, from the ``"rmse"`` or ``"nrmse"`` matrix.

        Parameters
        ----------
        metric : {"rmse", "nrmse"}, default="rmse"
            The error matrix to use (R² is a score, not an error).

        Returns
        -------
        fr : ndarray of shape (n_tasks - 1,)
            See :func:`skprospective.metrics.forgetting_ratio`.
        """
        return forgetting_ratio(self._error_matrix(metric))

    def _error_matrix(self, metric):
        if metric not in ("rmse", "nrmse"):
            raise ValueError(f"BWT and FR need an error matrix, 'rmse' or 'nrmse'; got "
                             f"{metric!r} (R² is a score, higher is better).")
        return self.matrices[metric]

    def to_frame(self):
        """Tidy long table: one row per (stage, task, metric).

        Columns: ``stage`` (index), ``trained_on`` (the stage's task), ``task`` (the task
        scored), ``metric``, ``value``, ``seen`` (whether ``task`` was learned by then)
        and ``fit_seconds`` (the stage's training time).

        Returns
        -------
        frame : pandas.DataFrame
            The long table.
        """
        rows = []
        for metric, M in self.matrices.items():
            for i, stage in enumerate(self.tasks):
                for j, task in enumerate(self.tasks):
                    rows.append({"stage": i, "trained_on": stage, "task": task,
                                 "metric": metric, "value": M[i, j],
                                 "seen": j <= i, "fit_seconds": self.fit_seconds[i]})
        return pd.DataFrame(rows)

    def summary(self):
        """One row per task: final scores, FR, BWT and the time of its stage.

        ``forgetting_ratio`` is FR(t) of the task (NaN for the last one, which nothing
        came after), ``backward_transfer`` is BWT at the stage that learned it (NaN for
        the first stage).

        Returns
        -------
        frame : pandas.DataFrame
            Indexed by task, in the order learned.
        """
        n = len(self.tasks)
        frame = self.final
        frame["forgetting_ratio"] = np.r_[self.forgetting, np.nan] if n else []
        frame["backward_transfer"] = np.r_[np.nan, self.bwt] if n else []
        frame["fit_seconds"] = self.fit_seconds
        frame.index.name = "task"
        return frame


def _is_task_aware(estimator):
    partial_fit = getattr(estimator, "partial_fit", None)
    return partial_fit is not None and "task" in inspect.signature(partial_fit).parameters


def _call(method, X, task, sequence, accepts_task):
    if accepts_task:
        return method(X, task=task, sequence=sequence)
    return method(X)


def _train_size(n_samples, test_size, what):
    """Samples in the training part of a time-ordered split; both parts non-empty."""
    if not 0 < test_size < 1:
        raise ValueError(f"test_size must be in (0, 1), got {test_size}.")
    n_train = int(round((1 - test_size) * n_samples))
    if n_train < 1 or n_train >= n_samples:
        raise ValueError(f"{what} has {n_samples} samples: it cannot be split with "
                         f"test_size={test_size} (both parts need samples).")
    return n_train


def split_task(X, y, sequence=None, test_size=0.2):
    """Time-ordered train/test split of one task: the last ``test_size`` is the test set.

    Parameters
    ----------
    X : array-like of shape (n_samples, n_features)
    y : array-like of shape (n_samples,) or (n_samples, n_outputs)
    sequence : array-like of shape (n_samples,), default=None
    test_size : float in (0, 1), default=0.2

    Returns
    -------
    split : tuple
        ``(X_train, y_train, X_test, y_test)``, plus ``(sequence_train, sequence_test)``
        when ``sequence`` is given.

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective.evaluation import split_task
    >>> X_tr, y_tr, X_te, y_te = split_task(np.arange(10)[:, None], np.arange(10.0))
    >>> y_tr.tolist(), y_te.tolist()
    ([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], [8.0, 9.0])
    """
    X, y = np.asarray(X), np.asarray(y)
    if len(X) != len(y):
        raise ValueError(f"X has {len(X)} samples but y has {len(y)}.")
    n_train = _train_size(len(X), test_size, "A task")
    parts = (X[:n_train], y[:n_train], X[n_train:], y[n_train:])
    if sequence is None:
        return parts
    sequence = np.asarray(sequence)
    if len(sequence) != len(X):
        raise ValueError(f"sequence has {len(sequence)} entries but X has {len(X)} samples.")
    return (*parts, sequence[:n_train], sequence[n_train:])


def task_holdout_split(task, test_size=0.2):
    """One ``cv=`` split that holds out the last ``test_size`` of every task.

    The continual-learning counterpart of :func:`split_task` for ``GridSearchCV`` and
    ``cross_validate``: the training fold is the first part of each task and the test
    fold its last part (in time order), so an estimator with
    ``fit_mode="sequential"`` learns every task in sequence and is scored on every
    task after the last one.

    Parameters
    ----------
    task : array-like of shape (n_samples,)
        Task label of each sample; a task's samples are taken in their order here.
    test_size : float in (0, 1), default=0.2

    Returns
    -------
    cv : list of one tuple
        ``[(train_indices, test_indices)]``, each sorted.

    Examples
    --------
    >>> from skprospective.evaluation import task_holdout_split
    >>> [(train, test)] = task_holdout_split(["a"] * 5 + ["b"] * 5, test_size=0.4)
    >>> train.tolist(), test.tolist()
    ([0, 1, 2, 5, 6, 7], [3, 4, 8, 9])
    """
    task = np.asarray(task)
    if task.ndim != 1 or len(task) == 0:
        raise ValueError(f"task must be a non-empty 1-D array, got shape {task.shape}.")
    train, test = [], []
    for label in ordered_unique(task.tolist()):
        rows = np.flatnonzero(task == label)
        n_train = _train_size(len(rows), test_size, f"Task {label!r}")
        train.append(rows[:n_train])
        test.append(rows[n_train:])
    return [(np.sort(np.concatenate(train)), np.sort(np.concatenate(test)))]


def _task_parts(label, value, test_size):
    """A task's (X_train, y_train, X_test, y_test, seq_train, seq_test)."""
    value = tuple(value)
    if len(value) in (2, 3):
        value = split_task(*value, test_size=test_size)
    if len(value) not in (4, 6):
        raise ValueError(
            f"Task {label!r}: expected (X, y), (X, y, sequence), (X_train, y_train, X_test, "
            f"y_test) or that plus (sequence_train, sequence_test); got {len(value)} items."
        )
    return value if len(value) == 6 else (*value, None, None)


def task_incremental(estimator, tasks, *, test_size=0.2):
    """Learn ``tasks`` in order and evaluate every task after every stage.

    Parameters
    ----------
    estimator : estimator
        A :class:`~skprospective.TaskIncrementalRegressor` (cloned, then fed with
        ``partial_fit``), or any scikit-learn regressor without a continual mode:
        it is refitted at every stage on the training data of all tasks seen so far
        (an upper-bound-style baseline that stores all data, stated as such).
    tasks : mapping of task label to tuple
        In learning order. Each value is ``(X, y)`` or ``(X, y, sequence)``, split in
        time order by :func:`split_task` (the last ``test_size`` of the task is its
        test set), or an explicit ``(X_train, y_train, X_test, y_test)`` with an
        optional ``sequence_train, sequence_test``.
    test_size : float, default=0.2
        Test fraction for tasks given unsplit.

    Returns
    -------
    result : ContinualResult
        Stage x task matrices (R², RMSE, NRMSE), ``bwt``, ``forgetting``,
        ``fit_seconds``, ``to_frame()`` and ``summary()``.

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import TaskIncrementalRegressor
    >>> rng = np.random.default_rng(0)
    >>> def task(shift):
    ...     X = rng.normal(size=(200, 2)); y = X[:, 0] + shift
    ...     return X[:150], y[:150], X[150:], y[150:]
    >>> est = TaskIncrementalRegressor(window=2, max_epochs=2, random_state=0)
    >>> result = task_incremental(est, {"a": task(0.0), "b": task(3.0)})
    >>> result.matrices["r2"].shape
    (2, 2)
    """
    estimator = clone(estimator)
    labels = list(tasks)
    if not labels:
        raise ValueError("tasks is empty: give at least one task.")
    parts = {label: _task_parts(label, tasks[label], test_size) for label in labels}
    accepts_task = _is_task_aware(estimator)
    matrices = {m: np.full((len(labels), len(labels)), np.nan) for m in METRICS}
    seconds = []
    seen = []
    for i, label in enumerate(labels):
        X_tr, y_tr, _, _, seq_tr, _ = parts[label]
        start = time.perf_counter()
        if accepts_task:
            estimator.partial_fit(X_tr, y_tr, task=label, sequence=seq_tr)
        else:
            seen.append((X_tr, y_tr))
            estimator.fit(np.concatenate([s[0] for s in seen]),
                          np.concatenate([s[1] for s in seen]))
        seconds.append(time.perf_counter() - start)
        for j, other in enumerate(labels):
            _, _, X_te, y_te, _, seq_te = parts[other]
            head = other if j <= i else label
            y_hat = _call(estimator.predict, X_te, head, seq_te, accepts_task)
            for metric, fn in METRICS.items():
                matrices[metric][i, j] = fn(y_te, y_hat)
    return ContinualResult(labels, matrices, seconds, estimator)
