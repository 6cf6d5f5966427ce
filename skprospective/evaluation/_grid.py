"""Experiment grids: task-incremental runs over estimators x task streams x seeds, in parallel.

Every cell is independent (its own clone of the estimator, its own seed), so the grid runs
on whatever joblib backend is active: local processes (``n_jobs``), a Dask cluster
(``with joblib.parallel_backend("dask"):`` and a ``distributed.Client``) or Ray's joblib
backend. A cell's result does not depend on where it ran.
"""

import time
import traceback
from dataclasses import dataclass

import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from sklearn.base import clone

from ._protocols import task_incremental

__all__ = ["run_grid"]

#: Columns of the frame :func:`run_grid` returns.
COLUMNS = ("estimator", "stream", "seed", "stage", "trained_on", "task", "metric", "value",
           "seen", "fit_seconds", "status", "error")


@dataclass(frozen=True)
class _Cell:
    estimator: str
    stream: str
    seed: int


def _with_seed(estimator, seed):
    """A clone of ``estimator`` with every ``random_state`` parameter set to ``seed``."""
    estimator = clone(estimator)
    names = [name for name in estimator.get_params(deep=True)
             if name == "random_state" or name.endswith("__random_state")]
    return estimator.set_params(**dict.fromkeys(names, seed))


def _run_cell(cell, estimator, stream, test_size, analyse):
    """One task-incremental run; a failure becomes a record instead of an exception."""
    start = time.perf_counter()
    try:
        result = task_incremental(_with_seed(estimator, cell.seed), stream, test_size=test_size)
        extra = {} if analyse is None else dict(analyse(result, stream))
    except Exception as exc:  # a failed cell must not end the grid: it is reported
        return cell, None, {}, f"{type(exc).__name__}: {exc}", traceback.format_exc(), (
            time.perf_counter() - start)
    return cell, result.to_frame(), extra, None, None, time.perf_counter() - start


def run_grid(estimators, streams, *, seeds=(0,), n_jobs=None, test_size=0.2, progress=True,
             scatter=True, analyse=None):
    """Run :func:`task_incremental` for every estimator x task stream x seed.

    Parameters
    ----------
    estimators : dict of str to estimator
        Unfitted estimators (a task-incremental one, or any scikit-learn regressor,
        which :func:`task_incremental` refits per stage). Each cell fits a clone with
        every ``random_state`` parameter (also nested ones, e.g. a pipeline's forest)
        set to the cell's seed.
    streams : dict of str to mapping
        Task streams in the form :func:`task_incremental` takes: task label ->
        ``(X, y)``, ``(X, y, sequence)`` or the split 4- or 6-tuple, in learning order.
    seeds : iterable of int, default=(0,)
        One cell per seed.
    n_jobs : int, default=None
        Parallel cells, passed to :class:`joblib.Parallel`: None runs serially unless
        a joblib backend context (e.g. ``parallel_backend("dask")``) says otherwise;
        -1 uses every core. The estimators' default thread policy (``n_threads="auto"``)
        runs each cell on one torch thread, so cells do not fight over cores.
    test_size : float, default=0.2
        Test share of each task given unsplit.
    progress : bool, default=True
        A tqdm bar over the cells (with an ETA).
    scatter : bool, default=True
        With the Dask backend, send each stream to the workers once instead of with
        every cell.
    analyse : callable, default=None
        ``analyse(result, stream) -> dict of str to DataFrame``, run in the cell's worker
        right after training on the :class:`ContinualResult` (whose ``estimator`` is the
        fitted model) and the stream: analyses that need the fitted model (robustness
        sweeps, probes) without shipping it back. The frames of every cell are stacked
        into ``frame.attrs["analyses"][name]``, with ``estimator``, ``stream`` and
        ``seed`` columns in front. An error in it fails the cell.

    Returns
    -------
    frame : pandas.DataFrame
        One row per (cell, stage, task, metric), columns :data:`COLUMNS`: the
        estimator's and stream's names, the seed, :meth:`ContinualResult.to_frame`'s
        columns, ``status`` ("ok" or "failed") and ``error`` (the exception's type and
        message for a failed cell, which then has a single row with NaN values).
        ``frame.attrs["cell_seconds"]`` maps each cell to its wall time,
        ``frame.attrs["tracebacks"]`` each failed cell to its traceback and
        ``frame.attrs["analyses"]`` holds what ``analyse`` returned.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.linear_model import Ridge
    >>> from skprospective.evaluation import run_grid
    >>> rng = np.random.default_rng(0)
    >>> X = rng.normal(size=(200, 2))
    >>> stream = {"a": (X[:100], X[:100, 0]), "b": (X[100:], X[100:, 1])}
    >>> frame = run_grid({"ridge": Ridge()}, {"toy": stream}, seeds=[0, 1], progress=False)
    >>> sorted(frame["seed"].unique().tolist()), frame["status"].unique().tolist()
    ([0, 1], ['ok'])
    >>> len(frame)  # 2 seeds x 2 stages x 2 tasks x 3 metrics
    24
    """
    if not estimators or not streams:
        raise ValueError("run_grid needs at least one estimator and one task stream.")
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds is empty: give at least one seed.")
    cells = [_Cell(e, s, seed) for e in estimators for s in streams for seed in seeds]
    stream_data = _scattered(streams) if scatter else dict(streams)
    jobs = (delayed(_run_cell)(cell, estimators[cell.estimator], stream_data[cell.stream],
                               test_size, analyse) for cell in cells)
    outputs = Parallel(n_jobs=n_jobs, return_as="generator_unordered")(jobs)
    outputs = _progress(outputs, len(cells), progress)
    frames, seconds, tracebacks, analyses = [], {}, {}, {}
    for cell, frame, extra, error, trace, elapsed in outputs:
        key = (cell.estimator, cell.stream, cell.seed)
        seconds[key] = elapsed
        if frame is None:
            tracebacks[key] = trace
            frame = pd.DataFrame([{"stage": np.nan, "trained_on": None, "task": None,
                                   "metric": None, "value": np.nan, "seen": None,
                                   "fit_seconds": np.nan}])
        frame.insert(0, "estimator", cell.estimator)
        frame.insert(1, "stream", cell.stream)
        frame.insert(2, "seed", cell.seed)
        frame["status"] = "failed" if error else "ok"
        frame["error"] = error
        frames.append(frame)
        for name, table in extra.items():
            table = table.copy()
            for i, (column, value) in enumerate(key_columns(cell)):
                table.insert(i, column, value)
            analyses.setdefault(name, []).append(table)
    order = {key: i for i, key in enumerate((c.estimator, c.stream, c.seed) for c in cells)}
    frames.sort(key=lambda f: order[tuple(f.iloc[0][["estimator", "stream", "seed"]])])
    result = pd.concat(frames, ignore_index=True)[list(COLUMNS)]
    result.attrs["cell_seconds"] = seconds
    result.attrs["tracebacks"] = tracebacks
    result.attrs["analyses"] = {
        name: pd.concat(tables, ignore_index=True).sort_values(
            ["estimator", "stream", "seed"], key=lambda c: c.map(_rank(cells, c.name)),
            kind="stable").reset_index(drop=True)
        for name, tables in analyses.items()}
    return result


def key_columns(cell):
    return (("estimator", cell.estimator), ("stream", cell.stream), ("seed", cell.seed))


def _rank(cells, column):
    """Position of each value of ``column`` in the order the cells were given."""
    order = {}
    for cell in cells:
        order.setdefault(getattr(cell, column), len(order))
    return order


def _scattered(streams):
    """Streams as Dask futures when the active joblib backend is Dask's, else unchanged."""
    from joblib.parallel import get_active_backend

    backend, _ = get_active_backend()
    client = getattr(backend, "client", None)
    if client is None:
        return dict(streams)
    return {name: client.scatter(stream, broadcast=True) for name, stream in streams.items()}


def _progress(outputs, total, enabled):
    if not enabled:
        return outputs
    from tqdm.auto import tqdm

    return tqdm(outputs, total=total, desc="grid cells", unit="cell")
