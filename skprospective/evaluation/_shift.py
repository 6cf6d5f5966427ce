"""Distribution shift between train and test inputs, and its relation to ΔR².

Dey et al. (TMLR 2025, "Resilience to distribution shift") relate the R² advantage of
prospective over conventional rehearsal to the Jensen–Shannon distance between the
training and test input distributions, with a linear trend across tasks and subjects.
"""

from numbers import Integral

import numpy as np
from scipy.spatial.distance import jensenshannon
from scipy.stats import linregress
from sklearn.utils.validation import check_array

__all__ = ["js_distance", "plot_shift_trend", "shift_trend"]

_AGGREGATES = {"mean": np.mean, "median": np.median, "max": np.max}


def js_distance(X_train, X_test, *, bins=30, aggregate="mean", base=2, return_per_feature=False):
    """Jensen–Shannon distance between train and test inputs, per feature and aggregated.

    For each feature, both samples are histogrammed on the **same** bin edges
    (``numpy.histogram_bin_edges`` of the pooled values, so the edges span both ranges),
    the counts are normalised to probabilities, and
    :func:`scipy.spatial.distance.jensenshannon` gives the distance (the square root of
    the JS divergence). With ``base=2`` each value lies in ``[0, 1]``: 0 for identical
    histograms, 1 for disjoint supports. The per-feature distances are then aggregated
    (the mean by default). This compares *marginal* distributions: it ignores changes in
    the dependence between features, and it depends on ``bins`` (finer bins give larger
    distances on finite samples), so compare values computed with the same settings.

    Parameters
    ----------
    X_train, X_test : array-like of shape (n_samples, n_features) or (n_samples,)
        The two samples; the numbers of samples may differ, the features must match.
    bins : int or str, default=30
        Passed to :func:`numpy.histogram_bin_edges` (e.g. ``"fd"``, ``"auto"``).
    aggregate : {"mean", "median", "max"}, default="mean"
        How per-feature distances are combined.
    base : float, default=2
        Logarithm base; 2 bounds the distance by 1.
    return_per_feature : bool, default=False
        Also return the per-feature distances.

    Returns
    -------
    distance : float
        Aggregated distance.
    per_feature : ndarray of shape (n_features,)
        Only when ``return_per_feature=True``.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.RandomState(0)
    >>> a = rng.normal(size=(1000, 2))
    >>> js_distance(a, a)
    0.0
    >>> d, per_feature = js_distance(a, a + [0.0, 3.0], return_per_feature=True)
    >>> bool(per_feature[0] == 0.0 and per_feature[1] > 0.8)
    True
    """
    if aggregate not in _AGGREGATES:
        raise ValueError(f"aggregate must be one of {sorted(_AGGREGATES)}, got {aggregate!r}.")
    if isinstance(bins, Integral) and bins < 1:
        raise ValueError(f"bins must be a positive int or a numpy bin rule, got {bins!r}.")
    A = check_array(X_train, dtype=np.float64, ensure_2d=False)
    B = check_array(X_test, dtype=np.float64, ensure_2d=False)
    A, B = A.reshape(A.shape[0], -1), B.reshape(B.shape[0], -1)
    if A.shape[1] != B.shape[1]:
        raise ValueError(
            f"X_train has {A.shape[1]} features but X_test has {B.shape[1]}."
        )
    per_feature = np.empty(A.shape[1])
    for j in range(A.shape[1]):
        edges = np.histogram_bin_edges(np.concatenate([A[:, j], B[:, j]]), bins=bins)
        p = np.histogram(A[:, j], bins=edges)[0]
        q = np.histogram(B[:, j], bins=edges)[0]
        # jensenshannon normalises p and q itself; clip tiny negative rounding to 0.
        per_feature[j] = max(0.0, float(jensenshannon(p, q, base=base)))
    distance = float(_AGGREGATES[aggregate](per_feature))
    return (distance, per_feature) if return_per_feature else distance


def shift_trend(js, delta_r2):
    """Fit a linear trend of ΔR² against JS distance across tasks or subjects.

    Parameters
    ----------
    js : array-like of shape (n_points,)
        JS distance between train and test inputs of each task/subject
        (see :func:`js_distance`).
    delta_r2 : array-like of shape (n_points,)
        R² difference for the same tasks/subjects, e.g. prospective − replay.

    Returns
    -------
    result : scipy.stats._stats_py.LinregressResult
        :func:`scipy.stats.linregress` result: ``slope`` (ΔR² per unit JS distance;
        positive means the advantage grows with shift), ``intercept``, ``rvalue``,
        ``pvalue`` (two-sided test of zero slope), ``stderr``, ``intercept_stderr``.

    Examples
    --------
    >>> trend = shift_trend([0.1, 0.2, 0.3, 0.4], [0.00, 0.01, 0.02, 0.03])
    >>> round(float(trend.slope), 6), round(float(trend.rvalue), 6)
    (0.1, 1.0)
    """
    js = np.asarray(js, dtype=np.float64).ravel()
    delta_r2 = np.asarray(delta_r2, dtype=np.float64).ravel()
    if js.shape != delta_r2.shape:
        raise ValueError(f"js and delta_r2 must have the same length, got {js.size} and {delta_r2.size}.")
    if js.size < 3:
        raise ValueError(f"a trend needs at least 3 points, got {js.size}.")
    return linregress(js, delta_r2)


def plot_shift_trend(js, delta_r2, *, labels=None, ax=None):
    """Scatter ΔR² against JS distance with the fitted trend line.

    Parameters
    ----------
    js, delta_r2 : array-like of shape (n_points,)
    labels : sequence of str, default=None
        Annotation of each point (e.g. task names).
    ax : matplotlib Axes, default=None

    Returns
    -------
    ax : matplotlib Axes

    Examples
    --------
    >>> ax = plot_shift_trend([0.1, 0.2, 0.3], [0.0, 0.02, 0.03], labels=["a", "b", "c"])
    >>> ax.get_xlabel()
    'JS distance (train vs test)'
    """
    import matplotlib.pyplot as plt

    trend = shift_trend(js, delta_r2)
    js = np.asarray(js, dtype=np.float64).ravel()
    if ax is None:
        _, ax = plt.subplots(figsize=(4.5, 3.5))
    ax.scatter(js, delta_r2)
    grid = np.linspace(js.min(), js.max(), 50)
    ax.plot(grid, trend.intercept + trend.slope * grid, "k--",
            label=f"slope {trend.slope:.3g}, r={trend.rvalue:.2f}, p={trend.pvalue:.2g}")
    for x, y, text in zip(js, np.ravel(delta_r2), labels or [], strict=False):
        ax.annotate(str(text), (x, y), fontsize=8, xytext=(3, 3), textcoords="offset points")
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.set_xlabel("JS distance (train vs test)")
    ax.set_ylabel("ΔR²")
    ax.legend(frameon=False, fontsize=8)
    return ax
