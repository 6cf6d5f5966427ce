"""Input checks shared by the estimators: task labels, sequences, splits."""

import numpy as np

from .._utils import as_label


def task_array(task, n_samples, default=0):
    """Per-sample task labels from a scalar, an array or None."""
    if task is None:
        return np.full(n_samples, default, dtype=object)
    if np.ndim(task) == 0:
        return np.full(n_samples, as_label(task), dtype=object)
    task = np.asarray(task, dtype=object)
    if task.shape != (n_samples,):
        raise ValueError(
            f"task must be a single label or have shape ({n_samples},) like X, got shape "
            f"{task.shape}."
        )
    return np.array([as_label(t) for t in task], dtype=object)


def check_sequence(sequence, n_samples):
    """Per-sample trial ids, or None."""
    if sequence is None:
        return None
    sequence = np.asarray(sequence)
    if sequence.shape != (n_samples,):
        raise ValueError(
            f"sequence must have shape ({n_samples},) like X, got shape {sequence.shape}."
        )
    return sequence


def runs(tasks, sequence):
    """Run ids that change wherever the task or the trial changes (training segments)."""
    n = len(tasks)
    change = np.ones(n, dtype=bool)
    change[1:] = tasks[1:] != tasks[:-1]
    if sequence is not None:
        change[1:] |= sequence[1:] != sequence[:-1]
    return np.cumsum(change)


def split_sizes(n_samples, validation_fraction, window, label):
    """Time-ordered train/validation sizes of one task; clear error when too short.

    The training part must hold at least one full window (and two samples, for one
    transition of the dynamics model).
    """
    n_valid = max(1, int(round(n_samples * validation_fraction)))
    n_train = n_samples - n_valid
    needed = max(2, window)
    if n_train < needed:
        minimum = int(np.ceil(needed / (1 - validation_fraction))) + 1
        raise ValueError(
            f"Task {label!r} has {n_samples} samples: too few for a time-ordered split into "
            f"training and validation parts whose training part is at least one window "
            f"(window={window}, validation_fraction={validation_fraction}); the series is "
            f"shorter than needed: give at least {minimum} samples or a smaller window."
        )
    return n_train, n_valid
