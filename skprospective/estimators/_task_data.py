"""From a task's raw samples to the scaled tensors the training loop and strategies use."""

from dataclasses import dataclass

import numpy as np
import torch

from .._utils import ordered_unique
from ..preprocessing import causal_window_indices
from ..rehearsal import rehearsal_paths
from ..strategies import TaskData
from ._validation import runs, split_sizes


@dataclass
class TaskSplit:
    """One task's raw samples, time-ordered, and where its training part ends."""

    label: object
    X: np.ndarray
    y: np.ndarray
    segment: np.ndarray  # run id of each sample (changes with the trial)
    n_train: int


@dataclass
class PreparedTask:
    """What one training round needs of a task (all scaled).

    Attributes
    ----------
    data : TaskData
        The training part, as the strategies see it.
    valid_windows, valid_targets : Tensor
        The validation part (early stopping).
    pool_windows, pool_targets : ndarray
        Windows of ``window + 1`` samples and targets of the steps offered to the
        rehearsal reservoir.
    """

    data: TaskData
    valid_windows: torch.Tensor
    valid_targets: torch.Tensor
    pool_windows: np.ndarray
    pool_targets: np.ndarray


def split_tasks(X, y, tasks, sequence, validation_fraction, window):
    """Per task, in order of first appearance, its samples and training size.

    Returns
    -------
    splits : list of TaskSplit
    """
    segment = runs(tasks, sequence)
    splits = []
    for label in ordered_unique(tasks):
        mask = tasks == label
        n_train, _ = split_sizes(int(mask.sum()), validation_fraction, window, label)
        splits.append(TaskSplit(label, X[mask], y[mask], segment[mask], n_train))
    return splits


def prepare_task(split, index, *, scaling, window, rehearsal_pool, horizon,
                 feature_names=None):
    """Scaled windows, transitions and rehearsal pool of one task.

    Parameters
    ----------
    split : TaskSplit
    index : int
        The task's position in the estimator's ``tasks_``.
    scaling : tuple of ndarray
        ``(x_mean, x_scale, y_mean, y_scale)``.
    window : int
    rehearsal_pool : {"validation", "all"}
        Which steps are offered to the reservoir.
    horizon : int
        Recorded steps after each offered step the reservoir keeps (imagination).
    feature_names : tuple of str, default=None
        The input columns' names, passed on to the strategies.

    Returns
    -------
    prepared : PreparedTask
    """
    x_mean, x_scale, y_mean, y_scale = scaling
    n_train, segment = split.n_train, split.segment
    start = n_train if rehearsal_pool == "validation" else 0
    xs = ((split.X - x_mean) / x_scale).astype(np.float32)
    ys = ((split.y - y_mean) / y_scale).astype(np.float32)
    # Windows of window + 1 samples: the one ending at k and the one ending at k - 1.
    extended = xs[causal_window_indices(len(xs), window + 1, segment)]
    same = segment[1:n_train] == segment[: n_train - 1]
    k = np.flatnonzero(same)
    transitions = tuple(torch.as_tensor(a) for a in (xs[k], ys[k], xs[k + 1]))
    # The validation part's own transitions (not across the train/validation cut).
    kv = n_train + np.flatnonzero(segment[n_train + 1:] == segment[n_train:-1])
    valid_transitions = tuple(torch.as_tensor(a) for a in (xs[kv], ys[kv], xs[kv + 1]))
    data = TaskData(
        label=split.label,
        index=index,
        windows=torch.as_tensor(extended[:n_train, 1:]),
        targets=torch.as_tensor(ys[:n_train]),
        transitions=transitions,
        scaling=scaling,
        buffer_extras=rehearsal_paths(xs, ys, segment, start, horizon),
        transition_windows=torch.as_tensor(extended[k, 1:]),
        series=(torch.as_tensor(xs[:n_train]), torch.as_tensor(ys[:n_train]),
                np.asarray(segment[:n_train])),
        feature_names=feature_names,
        valid_transitions=valid_transitions,
        valid_transition_windows=torch.as_tensor(extended[kv, 1:]),
    )
    return PreparedTask(
        data=data,
        valid_windows=torch.as_tensor(extended[n_train:, 1:]),
        valid_targets=torch.as_tensor(ys[n_train:]),
        pool_windows=extended[start:],
        pool_targets=ys[start:],
    )
