"""Plots of a task-incremental run: the stage x task matrix and per-task curves over stages."""

import numpy as np

_LABELS = {"r2": "R²", "rmse": "RMSE", "nrmse": "NRMSE"}


def _matrix(result, metric):
    if metric not in result.matrices:
        raise ValueError(
            f"metric must be one of {sorted(result.matrices)}, got {metric!r}."
        )
    return np.asarray(result.matrices[metric], dtype=float)


def plot_task_matrix(result, metric="r2", ax=None, cmap=None, annotate=True):
    """Heatmap of ``result.matrices[metric]``: rows are stages, columns are tasks.

    Cell ``(i, j)`` is the score on task ``j``'s test data after learning the ``i``-th
    task. Cells above the diagonal (tasks not learned yet, evaluated with the latest
    head) are drawn faded, with their values in italics.

    Parameters
    ----------
    result : ContinualResult
        Output of :func:`~skprospective.evaluation.task_incremental`.
    metric : {"r2", "rmse", "nrmse"}, default="r2"
    ax : matplotlib Axes, default=None
        Axes to draw on; a new figure when ``None``.
    cmap : str, default=None
        Colour map; ``"viridis"`` for R² (higher is better), ``"viridis_r"`` for errors.
    annotate : bool, default=True
        Write each cell's value.

    Returns
    -------
    ax : matplotlib Axes

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective.evaluation import ContinualResult
    >>> M = np.array([[0.9, 0.1], [0.7, 0.95]])
    >>> result = ContinualResult(["a", "b"], {"r2": M}, [1.0, 1.0], None)
    >>> ax = plot_task_matrix(result)
    >>> ax.get_xlabel(), [t.get_text() for t in ax.get_yticklabels()]
    ('evaluated task', ['after a', 'after b'])
    """
    import matplotlib.pyplot as plt  # lazily: importing the package must not need a display

    M = _matrix(result, metric)
    if ax is None:
        _, ax = plt.subplots(figsize=(1.0 + 0.9 * M.shape[1], 0.8 + 0.7 * M.shape[0]))
    if cmap is None:
        cmap = "viridis" if metric == "r2" else "viridis_r"
    n_stages, n_tasks = M.shape
    seen = np.arange(n_tasks)[None, :] <= np.arange(n_stages)[:, None]
    finite = M[np.isfinite(M)]
    vmin, vmax = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
    if metric == "r2":
        vmin, vmax = max(min(vmin, 0.0), -1.0), 1.0
    image = ax.imshow(np.where(seen, M, np.nan), cmap=cmap, vmin=vmin, vmax=vmax,
                      aspect="auto")
    ax.imshow(np.where(seen, np.nan, M), cmap=cmap, vmin=vmin, vmax=vmax, alpha=0.3,
              aspect="auto")
    if annotate:
        for i in range(n_stages):
            for j in range(n_tasks):
                if np.isfinite(M[i, j]):
                    ax.text(j, i, f"{M[i, j]:.2f}", ha="center", va="center", fontsize=8,
                            color="black" if seen[i, j] else "dimgray",
                            style="normal" if seen[i, j] else "italic")
    ax.set_xticks(range(n_tasks), [str(t) for t in result.tasks[:n_tasks]],
                  rotation=30, ha="right")
    ax.set_yticks(range(n_stages), [f"after {t}" for t in result.tasks[:n_stages]])
    ax.set_xlabel("evaluated task")
    ax.set_ylabel("stage")
    ax.figure.colorbar(image, ax=ax, label=_LABELS.get(metric, metric))
    return ax


def plot_stage_curves(result, metric="r2", ax=None):
    """One line per task: its score after each stage, from the stage it was learned on.

    Flat lines mean no forgetting; a line falling after its first point is a task
    being forgotten.

    Parameters
    ----------
    result : ContinualResult
        Output of :func:`~skprospective.evaluation.task_incremental`.
    metric : {"r2", "rmse", "nrmse"}, default="r2"
    ax : matplotlib Axes, default=None
        Axes to draw on; a new figure when ``None``.

    Returns
    -------
    ax : matplotlib Axes

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective.evaluation import ContinualResult
    >>> M = np.array([[0.9, 0.1], [0.7, 0.95]])
    >>> result = ContinualResult(["a", "b"], {"r2": M}, [1.0, 1.0], None)
    >>> ax = plot_stage_curves(result)
    >>> [line.get_ydata().tolist() for line in ax.get_lines()]
    [[0.9, 0.7], [0.95]]
    """
    import matplotlib.pyplot as plt

    M = _matrix(result, metric)
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 3.5))
    n_stages = M.shape[0]
    for j, task in enumerate(result.tasks[: M.shape[1]]):
        stages = np.arange(j, n_stages)
        ax.plot(stages, M[j:, j], marker="o", ms=4, label=str(task))
    ax.set_xticks(range(n_stages), [str(t) for t in result.tasks[:n_stages]],
                  rotation=30, ha="right")
    ax.set_xlabel("after learning")
    ax.set_ylabel(_LABELS.get(metric, metric))
    ax.legend(frameon=False, fontsize=8)
    return ax


__all__ = ["plot_stage_curves", "plot_task_matrix"]
