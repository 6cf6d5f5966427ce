"""Task-free evaluation: mode-recognition metrics and the stitched-stream protocol."""

import warnings

import numpy as np
import pandas as pd
from sklearn.base import clone
from sklearn.metrics import balanced_accuracy_score, confusion_matrix

from ..metrics import r2, rmse

__all__ = ["mode_metrics", "steady_state_mask", "stitch_stream", "task_free_evaluation"]


def stitch_stream(stream, *, order=None, repeats=1):
    """Join the held-out parts of a task stream into one continuous recording.

    The test part of every task is appended in ``order`` (``repeats`` times), under one
    sequence id, so that causal windows cross each change of task as a wearer's sensors
    would: the first windows after a change mix the two activities.

    Parameters
    ----------
    stream : dict
        Task label -> ``(X_train, y_train, X_test, y_test, sequence_train,
        sequence_test)`` (see :func:`task_stream`).
    order : list, default=None
        Tasks in the order they are stitched; None keeps the stream's order.
    repeats : int, default=1
        How many times the whole order is repeated (more transitions per stream).

    Returns
    -------
    X : ndarray of shape (n_samples, n_features)
    y : ndarray of shape (n_samples,) or (n_samples, n_outputs)
    task : ndarray of shape (n_samples,), dtype object
        The true task of each sample.

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective.evaluation import stitch_stream, task_stream
    >>> X = np.arange(20.0)[:, None]; task = np.repeat(["walk", "ramp"], 10)
    >>> X_s, y_s, task_s = stitch_stream(task_stream(X, X.ravel(), task, test_size=0.2),
    ...                                  order=["ramp", "walk"], repeats=2)
    >>> task_s.tolist()
    ['ramp', 'ramp', 'walk', 'walk', 'ramp', 'ramp', 'walk', 'walk']
    """
    labels = list(stream) if order is None else list(order)
    unknown = [label for label in labels if label not in stream]
    if unknown:
        raise ValueError(f"Unknown task(s) {unknown}; the stream has {list(stream)}.")
    if int(repeats) < 1:
        raise ValueError(f"repeats must be at least 1, got {repeats}.")
    parts = [label for _ in range(int(repeats)) for label in labels]
    X = np.concatenate([np.asarray(stream[label][2], dtype=float) for label in parts])
    y = np.concatenate([np.asarray(stream[label][3], dtype=float) for label in parts])
    task = np.concatenate([np.full(len(stream[label][2]), label, dtype=object)
                           for label in parts])
    return X, y, task


def _changes(labels):
    labels = np.asarray(labels, dtype=object)
    return np.flatnonzero(labels[1:] != labels[:-1]) + 1


def steady_state_mask(task, sample_rate, *, after=0.3):
    """True on the samples more than ``after`` seconds past the last change of task (or the start).

    Where mode recognition is scored in steady state: the windows just after a change
    still hold the previous activity.

    Parameters
    ----------
    task : array-like of shape (n_samples,)
        The true task of each sample, in time order.
    sample_rate : float
        Samples per second.
    after : float, default=0.3
        Seconds after a change that are not steady state (the delay a mode switch is
        allowed).

    Returns
    -------
    steady : ndarray of shape (n_samples,), dtype bool

    Examples
    --------
    >>> steady_state_mask(["walk"] * 4 + ["stairs"] * 4, sample_rate=10, after=0.15).tolist()
    [False, False, True, True, False, False, True, True]
    """
    task = np.asarray(task, dtype=object)
    if task.ndim != 1:
        raise ValueError(f"task must be 1-D, got shape {task.shape}.")
    if not sample_rate > 0:
        raise ValueError(f"sample_rate must be positive, got {sample_rate}.")
    # Seconds since the start of the current task's stretch (the recording's start
    # counts as a change: its first windows are padded, not steady either).
    # Counted in samples, then divided once: a running sum of 1 / sample_rate drifts (at
    # 100 Hz thirty steps of 0.01 exceed 0.3).
    count = np.zeros(len(task), dtype=np.int64)
    for i in range(1, len(task)):
        count[i] = 0 if task[i] != task[i - 1] else count[i - 1] + 1
    return count / sample_rate > after


def mode_metrics(true, decided, sample_rate, *, labels=None, steady_after=0.3):
    """How well decided modes follow the true ones: accuracy, delay, false switches.

    Parameters
    ----------
    true : array-like of shape (n_samples,)
        The true mode of each sample, in time order.
    decided : array-like of shape (n_samples,)
        The mode in force (e.g. :func:`skprospective.deploy.decide_modes`, or
        ``predict_task`` for window-by-window decisions).
    sample_rate : float
        Samples per second.
    labels : list, default=None
        Row/column order of the confusion matrix; None sorts the labels seen.
    steady_after : float, default=0.3
        Seconds after a true change (or the start) that are not steady locomotion (see
        :func:`steady_state_mask`): a wrong switch there is a transition error, counted
        in ``false_switches`` but not in ``steady_false_switches``.

    Returns
    -------
    metrics : dict
        ``balanced_accuracy``; ``confusion`` (a DataFrame, true modes as rows);
        ``switch_delays`` (seconds from each true change of mode to the first sample
        decided as the new mode, NaN where it never was before the next change);
        ``mean_switch_delay`` (over the changes that were followed); ``missed_changes``;
        ``false_switches`` (switches to a mode other than the true one, anywhere) and
        ``false_switches_per_minute`` (of the whole stream); ``steady_false_switches``
        (those in steady locomotion, more than ``steady_after`` seconds after a true
        change) and ``steady_false_switches_per_minute`` (per minute of steady
        locomotion); ``switches``.

    Examples
    --------
    >>> true = ["walk"] * 10 + ["stairs"] * 10
    >>> decided = ["walk"] * 12 + ["stairs"] * 8
    >>> m = mode_metrics(true, decided, sample_rate=10)
    >>> m["mean_switch_delay"], m["false_switches"]
    (0.2, 0)
    >>> wrong = ["walk"] * 10 + ["run"] + ["stairs"] * 9   # a wrong mode on the way
    >>> m = mode_metrics(true, wrong, sample_rate=10)
    >>> m["false_switches"], m["steady_false_switches"]
    (1, 0)
    """
    true = np.asarray(true, dtype=object)
    decided = np.asarray(decided, dtype=object)
    if true.shape != decided.shape or true.ndim != 1:
        raise ValueError(f"true and decided must be 1-D and of the same length, got "
                         f"{true.shape} and {decided.shape}.")
    if not sample_rate > 0:
        raise ValueError(f"sample_rate must be positive, got {sample_rate}.")
    if not steady_after >= 0:
        raise ValueError(f"steady_after must be a non-negative number of seconds, got "
                         f"{steady_after}.")
    if labels is None:
        labels = sorted(set(true.tolist()) | set(decided.tolist()), key=str)
    bounds = [*_changes(true).tolist(), len(true)]
    delays = []
    for start, end in zip(bounds[:-1], bounds[1:]):
        hits = np.flatnonzero(decided[start:end] == true[start])
        delays.append(hits[0] / sample_rate if hits.size else np.nan)
    delays = np.asarray(delays, dtype=float)
    switches = _changes(decided)
    wrong = switches[decided[switches] != true[switches]]
    false = int(wrong.size)
    minutes = len(true) / sample_rate / 60
    steady = steady_state_mask(true, sample_rate, after=steady_after)
    steady_false = int(steady[wrong].sum())
    steady_minutes = steady.sum() / sample_rate / 60
    with warnings.catch_warnings():
        # A wrong switch to a mode absent from the true sequence is a normal error here;
        # balanced accuracy is the mean recall over the true modes either way. A stream
        # of one mode, decided right, has a 1 x 1 confusion matrix: the right shape.
        warnings.filterwarnings("ignore", "y_pred contains classes not in y_true")
        warnings.filterwarnings("ignore", "A single label was found")
        balanced = float(balanced_accuracy_score(true.astype(str), decided.astype(str)))
        confusion = confusion_matrix(true, decided, labels=labels)
    return {
        "balanced_accuracy": balanced,
        "confusion": pd.DataFrame(confusion, index=labels, columns=labels),
        "switch_delays": delays,
        "mean_switch_delay": float(np.nanmean(delays)) if np.any(~np.isnan(delays))
        else float("nan"),
        "missed_changes": int(np.isnan(delays).sum()),
        "switches": int(switches.size),
        "false_switches": false,
        "false_switches_per_minute": false / minutes if minutes else float("nan"),
        "steady_false_switches": steady_false,
        "steady_false_switches_per_minute": (steady_false / steady_minutes if steady_minutes
                                             else float("nan")),
    }


def task_free_evaluation(estimator, stream, sample_rate, *, order=None, repeats=1,
                         threshold=0.8, dwell=0.1, period=0.03, shared_head=True):
    """Learn a stream's tasks, then predict one stitched stream without being told the task.

    The estimator learns the tasks in order (``partial_fit``), then predicts the stitched
    held-out stream (:func:`stitch_stream`) four ways: the true task of every sample
    (``oracle``), the recogniser's decision per window (``auto``), decisions over time
    through :func:`~skprospective.deploy.decide_modes` (``switched``: threshold, dwell and
    recognition period), and the heads blended by the recogniser's probabilities (``soft``).
    With ``shared_head`` a copy with ``head="shared"`` (needs no task at all) learns the
    same stream as the reference a task-free model must beat.

    Parameters
    ----------
    estimator : TaskIncrementalRegressor or ProspectiveRehearsalRegressor
        Unfitted; cloned.
    stream : dict
        See :func:`task_stream`.
    sample_rate : float
        Samples per second of the recording.
    order : list, default=None
        Stitching order (see :func:`stitch_stream`); learning follows the stream.
    repeats : int, default=1
        See :func:`stitch_stream`.
    threshold : float, default=0.8
        See :class:`~skprospective.deploy.ModeSwitcher`.
    dwell : float, default=0.1
        Seconds; see :class:`~skprospective.deploy.ModeSwitcher`.
    period : float or None, default=0.03
        Seconds between two recognitions (None: every sample); see
        :class:`~skprospective.deploy.ModeSwitcher`.
    shared_head : bool, default=True
        Also learn and score the shared-head reference.

    Returns
    -------
    scores : pandas.DataFrame
        One row per way of predicting: ``r2``, ``rmse``, and for ``auto`` and
        ``switched`` the :func:`mode_metrics` scalars.

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import TaskIncrementalRegressor
    >>> from skprospective.evaluation import task_free_evaluation, task_stream
    >>> t = np.arange(800) / 100
    >>> task = np.repeat(["slow", "fast"], 400)
    >>> X = np.c_[np.sin(2 * np.pi * t * np.where(task == "slow", 1, 3))]
    >>> stream = task_stream(X, X.ravel(), task)
    >>> est = TaskIncrementalRegressor(window=8, max_epochs=2, random_state=0)
    >>> scores = task_free_evaluation(est, stream, sample_rate=100, shared_head=False)
    >>> scores.index.tolist()
    ['oracle', 'auto', 'switched', 'soft']
    """
    from ..deploy import decide_modes

    model = clone(estimator)
    for label, (X_tr, y_tr, _, _, s_tr, _) in stream.items():
        model.partial_fit(X_tr, y_tr, task=label, sequence=s_tr)
    X, y, task = stitch_stream(stream, order=order, repeats=repeats)
    proba = model.predict_task_proba(X)
    per_window = np.array(model.tasks_, dtype=object)[proba.argmax(axis=1)]
    switched = decide_modes(proba, model.tasks_, sample_rate, threshold=threshold,
                            dwell=dwell, period=period)
    predictions = {"oracle": model.predict(X, task=task),
                   "auto": model.predict(X, task=per_window),
                   "switched": model.predict(X, task=switched),
                   "soft": model.predict(X, task="soft")}
    rows = {}
    for name, pred in predictions.items():
        rows[name] = {"r2": r2(y, pred), "rmse": rmse(y, pred)}
    for name, decided in (("auto", per_window), ("switched", switched)):
        metrics = mode_metrics(task, decided, sample_rate, labels=list(model.tasks_))
        rows[name].update({key: value for key, value in metrics.items()
                           if np.isscalar(value)})
    if shared_head:
        shared = clone(estimator).set_params(head="shared")
        for label, (X_tr, y_tr, _, _, s_tr, _) in stream.items():
            shared.partial_fit(X_tr, y_tr, task=label, sequence=s_tr)
        pred = shared.predict(X)
        rows["shared_head"] = {"r2": r2(y, pred), "rmse": rmse(y, pred)}
    return pd.DataFrame.from_dict(rows, orient="index")
