"""Task-balanced reservoir of kept time steps (the rehearsal buffer).

The buffer stores, for each kept time step ``k`` of a task, the causal window of
``window + 1`` samples ending at ``k`` (so both the window ending at ``k`` and the one
ending at ``k - 1`` are at hand) and the target ``y_k``. For multi-step imagination it
also keeps the recorded samples after ``k`` (``future``), the targets from ``k - 1`` on
(``paths``) and where ``k`` sits in its trial. What is *rehearsed* from these items
(originals, imagined or noisy copies) is decided by the strategy and rebuilt after every
task, because imagined samples depend on the current model.
"""

from dataclasses import dataclass

import numpy as np
import torch

from ..preprocessing import segment_starts

#: Optional per-step arrays a :class:`RehearsalItems` keeps beside each window.
EXTRA_FIELDS = ("future", "paths", "n_future", "positions")
#: Layout of :meth:`TaskBalancedReservoir.state_dict` (1: whole windows; 2: packed rows).
STATE_LAYOUT = 2


@dataclass
class RehearsalItems:
    """Kept time steps of one task, lowest reservoir priority first.

    ``future``, ``paths``, ``n_future`` and ``positions`` (see
    :func:`rehearsal_paths`) are None when the buffer was filled without them
    (e.g. restored by ``load_model``). The parameters are kept as attributes of the
    same names.

    Parameters
    ----------
    windows : ndarray of shape (m, window + 1, n_features)
        Scaled windows ending at each kept step ``k``, with the sample before them.
    targets : ndarray of shape (m, n_outputs)
        Scaled targets ``y_k``.
    keys : ndarray of shape (m,)
        Uniform reservoir priorities, ascending.
    future : ndarray of shape (m, horizon - 1, n_features), default=None
        Recorded samples ``x_{k+1} ... x_{k+horizon-1}``.
    paths : ndarray of shape (m, horizon + 1, n_outputs), default=None
        Recorded targets ``y_{k-1} ... y_{k+horizon-1}``.
    n_future : ndarray of shape (m,), default=None
        Recorded steps after ``k`` in the same trial (less than ``horizon`` near its end).
    positions : ndarray of shape (m,), default=None
        Position of ``k`` in its trial.
    """

    windows: np.ndarray  # (m, window + 1, n_features), scaled
    targets: np.ndarray  # (m, n_outputs), scaled
    keys: np.ndarray  # (m,) uniform priorities
    future: np.ndarray = None  # (m, horizon - 1, n_features): x_{k+1} ... x_{k+horizon-1}
    paths: np.ndarray = None  # (m, horizon + 1, n_outputs): y_{k-1} ... y_{k+horizon-1}
    n_future: np.ndarray = None  # (m,) recorded steps after k in the same trial (< horizon)
    positions: np.ndarray = None  # (m,) position of k in its trial

    def __len__(self):
        return len(self.keys)

    def head(self, n):
        """The ``n`` items of lowest priority (a uniform random subset of all ever added).

        Parameters
        ----------
        n : int
            How many items to keep.

        Returns
        -------
        items : RehearsalItems
            The first ``n`` items.
        """
        return RehearsalItems(
            self.windows[:n], self.targets[:n], self.keys[:n],
            **{k: None if getattr(self, k) is None else getattr(self, k)[:n] for k in EXTRA_FIELDS},
        )

    @property
    def horizon(self):
        """Longest imagination horizon the stored future allows (1 without it)."""
        return 1 if self.future is None else self.future.shape[1] + 1


class TaskBalancedReservoir:
    """Reservoir sampling with an equal share of ``capacity`` per seen task.

    Every added time step draws a uniform random priority; a task keeps the steps
    of lowest priority. That is reservoir sampling: the kept steps are a uniform
    random subset of all steps ever offered for the task, and shrinking a task's
    share (when a new task arrives) keeps that property.

    Parameters
    ----------
    capacity : int
        Maximum number of rehearsal *samples* over all tasks.
    random_state : numpy.random.Generator
        Draws the priorities.

    Examples
    --------
    >>> import numpy as np
    >>> buf = TaskBalancedReservoir(10, np.random.default_rng(0))
    >>> for t in ("walk", "ramp", "stairs"):
    ...     buf.add(t, np.zeros((50, 4, 2)), np.zeros((50, 1)))
    >>> buf.rebalance(steps=buf.quota())
    >>> {t: len(buf.items[t]) for t in buf.items}
    {'walk': 3, 'ramp': 3, 'stairs': 3}
    >>> copy = TaskBalancedReservoir(0, np.random.default_rng(1)).load_state_dict(buf.state_dict())
    >>> copy.capacity, {t: len(copy.items[t]) for t in copy.items}
    (10, {'walk': 3, 'ramp': 3, 'stairs': 3})
    """

    def __init__(self, capacity, random_state):
        self.capacity = int(capacity)
        self.rng = random_state
        self.items = {}
        self.offered = {}

    def quota(self, task=None):
        """Rehearsal samples allowed per task.

        With ``task``, no more than the steps ever offered for it: the number of
        samples conventional replay would rehearse, which every strategy matches so
        that no strategy gains from more data.

        Parameters
        ----------
        task : object, default=None
            A task label already added.

        Returns
        -------
        quota : int
            ``capacity // n_tasks``, capped by the steps offered for ``task``.
        """
        share = self.capacity // max(len(self.items), 1)
        return share if task is None else min(share, self.offered[task])

    def add(self, task, windows, targets, **extras):
        """Offer a task's validation time steps to the reservoir.

        ``extras`` are per-step arrays kept alongside (``future``, ``paths``,
        ``n_future``, ``positions``; see :func:`rehearsal_paths`). They never
        change which steps are kept.

        Parameters
        ----------
        task : object
            The task label.
        windows : ndarray of shape (n, window + 1, n_features)
            Scaled windows of the offered steps.
        targets : ndarray of shape (n, n_outputs)
            Their scaled targets.
        **extras : ndarray
            Per-step arrays named in :data:`EXTRA_FIELDS`.
        """
        unknown = set(extras) - set(EXTRA_FIELDS)
        if unknown:
            raise TypeError(f"unknown rehearsal item fields {sorted(unknown)}")
        keys = self.rng.random(len(windows))
        self.offered[task] = self.offered.get(task, 0) + len(windows)
        extras = {k: extras.get(k) for k in EXTRA_FIELDS}
        if task in self.items:
            old = self.items[task]
            windows = np.concatenate([old.windows, windows])
            targets = np.concatenate([old.targets, targets])
            keys = np.concatenate([old.keys, keys])
            for k, new in extras.items():
                before = getattr(old, k)
                compatible = (before is not None and new is not None
                              and before.shape[1:] == new.shape[1:])
                extras[k] = np.concatenate([before, new]) if compatible else None
        order = np.argsort(keys, kind="stable")
        extras = {k: None if v is None else v[order] for k, v in extras.items()}
        self.items[task] = RehearsalItems(windows[order], targets[order], keys[order], **extras)

    def rebalance(self, steps):
        """Keep at most ``steps`` time steps (those of lowest priority) of every task.

        Parameters
        ----------
        steps : int
            Time steps to keep per task.
        """
        for task, items in self.items.items():
            self.items[task] = items.head(steps)

    def state_dict(self):
        """Plain values and tensors that restore the kept items (see :meth:`load_state_dict`).

        Compact: the windows of one task overlap (each kept step's window shares all but
        one sample with its neighbours'), so each task stores its distinct sample rows
        once (``samples``, bit for bit) and every window, and the recorded ``future``,
        as int32 indices into them.

        Returns
        -------
        state : dict
        """
        items = []
        for i in self.items.values():
            packed = [i.windows] + ([] if i.future is None else [i.future])
            rows, (windows, *future) = pack_rows(*packed)
            state = {"samples": torch.as_tensor(rows), "windows": torch.as_tensor(windows),
                     "targets": torch.as_tensor(i.targets), "keys": torch.as_tensor(i.keys)}
            if future:
                state["future"] = torch.as_tensor(future[0])
            for k in EXTRA_FIELDS:
                if k != "future" and getattr(i, k) is not None:
                    state[k] = torch.as_tensor(getattr(i, k))
            items.append(state)
        return {
            "layout": STATE_LAYOUT,
            "capacity": self.capacity,
            "labels": list(self.items),
            "offered": [self.offered[k] for k in self.items],
            "items": items,
        }

    def load_state_dict(self, state):
        """Replace the kept items with those of ``state`` (from :meth:`state_dict`).

        Also reads the state of earlier versions (layout 1: every window stored whole,
        as in model files of format version 1).

        Parameters
        ----------
        state : dict

        Returns
        -------
        self : TaskBalancedReservoir
        """
        self.capacity = int(state["capacity"])
        self.items, self.offered = {}, {}
        if state.get("layout", 1) == 1:
            for label, (w, t, k), extras, offered in zip(
                state["labels"], state["items"], state["extras"], state["offered"]
            ):
                self.items[label] = RehearsalItems(
                    w.numpy(), t.numpy(), k.numpy(), **{n: v.numpy() for n, v in extras.items()}
                )
                self.offered[label] = offered
            return self
        if state["layout"] > STATE_LAYOUT:
            raise ValueError(f"Reservoir state layout {state['layout']} is newer than this "
                             f"version reads ({STATE_LAYOUT}).")
        for label, item, offered in zip(state["labels"], state["items"], state["offered"]):
            samples = item["samples"].numpy()
            extras = {k: item[k].numpy() for k in EXTRA_FIELDS if k in item and k != "future"}
            if "future" in item:
                extras["future"] = unpack_rows(samples, item["future"].numpy())
            self.items[label] = RehearsalItems(
                unpack_rows(samples, item["windows"].numpy()), item["targets"].numpy(),
                item["keys"].numpy(), **extras,
            )
            self.offered[label] = offered
        return self


def pack_rows(*arrays):
    """The distinct rows of arrays of samples, and where each sample is among them.

    Parameters
    ----------
    *arrays : ndarray of shape (..., n_features)
        Same ``n_features`` and dtype.

    Returns
    -------
    rows : ndarray of shape (n_distinct, n_features)
        Every distinct sample once, in order of first appearance (compared bit for
        bit, so ``-0.0`` and ``0.0`` stay apart and ``unpack_rows`` restores the
        arrays exactly).
    indices : list of ndarray of int32
        For each array, its shape without the last axis: the row of each sample.

    Examples
    --------
    >>> import numpy as np
    >>> windows = np.array([[[1.0], [2.0]], [[2.0], [3.0]]])
    >>> rows, (index,) = pack_rows(windows)
    >>> rows.ravel().tolist(), index.tolist()
    ([1.0, 2.0, 3.0], [[0, 1], [1, 2]])
    >>> bool(np.array_equal(unpack_rows(rows, index), windows))
    True
    """
    width = arrays[0].shape[-1]
    flat = np.ascontiguousarray(np.concatenate([a.reshape(-1, width) for a in arrays]))
    if len(flat) == 0:
        return flat, [np.zeros(a.shape[:-1], dtype=np.int32) for a in arrays]
    keys = flat.view(np.dtype((np.void, flat.dtype.itemsize * width))).ravel()
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")  # rows in order of first appearance
    rank = np.empty(len(order), dtype=np.int32)
    rank[order] = np.arange(len(order), dtype=np.int32)
    first, inverse = first[order], rank[inverse.ravel()]
    indices, start = [], 0
    for a in arrays:
        n = int(np.prod(a.shape[:-1]))
        indices.append(inverse[start:start + n].reshape(a.shape[:-1]))
        start += n
    return flat[first], indices


def unpack_rows(rows, index):
    """Inverse of :func:`pack_rows`: ``rows[index]``, shape ``index.shape + (n_features,)``.

    Parameters
    ----------
    rows : ndarray of shape (n_distinct, n_features)
    index : ndarray of int

    Returns
    -------
    samples : ndarray
    """
    return rows[index.astype(np.intp)]


def rehearsal_paths(xs, ys, segment, start, horizon=1):
    """What the reservoir keeps beside each window for ``horizon``-step imagination.

    Parameters
    ----------
    xs : ndarray of shape (n, n_features)
        A task's scaled samples in time order.
    ys : ndarray of shape (n, n_outputs)
    segment : array-like of shape (n,)
        Trial (run) id of each sample; nothing reaches across a change.
    start : int
        First step offered (the start of the validation part).
    horizon : int, default=1

    Returns
    -------
    extras : dict
        For each step ``k >= start``: ``future`` (recorded ``x_{k+1} ...
        x_{k+horizon-1}``, the trial's last sample repeated past its end),
        ``paths`` (``y_{k-1} ... y_{k+horizon-1}``, padded the same way and at the
        trial's start), ``n_future`` (recorded steps after ``k`` in the trial, at
        most ``horizon - 1``) and ``positions`` (``k`` minus the trial's first index).

    Examples
    --------
    >>> import numpy as np
    >>> xs = np.arange(6.0)[:, None]; ys = 10 * xs
    >>> extras = rehearsal_paths(xs, ys, [0, 0, 0, 1, 1, 1], start=1, horizon=3)
    >>> extras["future"][:, :, 0].tolist()
    [[2.0, 2.0], [2.0, 2.0], [4.0, 5.0], [5.0, 5.0], [5.0, 5.0]]
    >>> extras["n_future"].tolist(), extras["positions"].tolist()
    ([1, 0, 2, 1, 0], [1, 2, 0, 1, 2])
    >>> extras["paths"][0, :, 0].tolist()
    [0.0, 10.0, 20.0, 20.0]
    """
    n = len(xs)
    first = segment_starts(n, np.asarray(segment))
    last = n - 1 - segment_starts(n, np.asarray(segment)[::-1])[::-1]
    k = np.arange(start, n)
    first, last = first[k], last[k]
    ahead = np.arange(1, horizon)
    future = np.minimum(k[:, None] + ahead[None, :], last[:, None])
    path = np.clip(k[:, None] + np.arange(-1, horizon)[None, :], first[:, None], last[:, None])
    return {
        "future": xs[future],
        "paths": ys[path],
        "n_future": np.minimum(last - k, horizon - 1),
        "positions": k - first,
    }
