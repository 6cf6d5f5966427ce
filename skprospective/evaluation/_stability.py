"""Stability of predicted joint trajectories: Lyapunov exponents by the Eckmann method.

Dey et al. (TMLR 2025, gait stability assessment) compare the first two Lyapunov
exponents of foot trajectories produced with and without prospective rehearsal
(lower is more stable), computed with the method of Eckmann et al. (1986); here with
``nolds.lyap_e``.
"""

from numbers import Integral

import numpy as np
import pandas as pd
from sklearn.utils.validation import check_array

from .._compat import import_nolds

__all__ = ["lyapunov_exponents", "stability_table"]


def lyapunov_exponents(
    trajectory,
    *,
    emb_dim=10,
    matrix_dim=4,
    tau=0.01,
    decimate=1,
    min_tsep=None,
    min_nb=None,
):
    """Lyapunov exponents of a (predicted or recorded) joint trajectory.

    Thin wrapper of ``nolds.lyap_e`` (Eckmann et al. 1986): the series is delay-embedded
    in ``emb_dim`` dimensions, a ``matrix_dim`` × ``matrix_dim`` Jacobian is fitted by
    least squares around every point from its neighbours, and the exponents are the
    mean log growth rates of the QR decomposition of the Jacobian products, divided by
    the step ``m = (emb_dim - 1) / (matrix_dim - 1)`` and by ``tau``.

    Defaults for gait recorded at 100 Hz (strides of 1–2 s): ``emb_dim=10`` and
    ``matrix_dim=4`` embed 0.1 s of signal and fit the Jacobian over steps of
    ``m = 3`` samples (30 ms); ``tau=0.01`` s makes the exponents rates per second.
    At 200 Hz pass ``tau=0.005, decimate=2`` to keep the same time scales (the series is
    sub-sampled by 2 first and ``tau`` multiplied by ``decimate``). ``min_tsep`` (the
    minimum time separation of neighbours) defaults to ``emb_dim`` samples, so that a
    point's neighbours never share samples with it and come mostly from other strides.

    Only **relative** comparisons are meaningful: the values depend strongly on
    ``emb_dim``, ``matrix_dim``, sampling rate, length and noise (even a pure sine gets
    a small positive first exponent from finite-sample fitting). Compare trajectories of
    the same length, rate and settings — e.g. two models' predictions and the ground
    truth of the same test recording (:func:`stability_table`). The cost grows with the
    square of the length (about 1 s for 3000 samples).

    Parameters
    ----------
    trajectory : array-like of shape (n_samples,) or (n_samples, n_outputs)
        Time-ordered series; each column of a 2-D array is analysed separately.
    emb_dim : int, default=10
        Embedding dimension; ``emb_dim - 1`` must be divisible by ``matrix_dim - 1``.
    matrix_dim : int, default=4
        Number of exponents estimated.
    tau : float, default=0.01
        Sampling interval in seconds (the exponents' time unit).
    decimate : int, default=1
        Keep every ``decimate``-th sample before embedding.
    min_tsep : int, default=None
        Minimal temporal separation of neighbours, in (decimated) samples; ``None``
        means ``emb_dim``.
    min_nb : int, default=None
        Minimal number of neighbours; ``None`` is nolds' default
        ``min(2 * matrix_dim, matrix_dim + 4)``.

    Returns
    -------
    exponents : ndarray of shape (matrix_dim,) or (n_outputs, matrix_dim)
        Exponents in decreasing order (per second when ``tau`` is in seconds).

    Examples
    --------
    >>> import numpy as np
    >>> x = np.empty(1000)
    >>> x[0] = 0.3
    >>> for i in range(1, x.size):
    ...     x[i] = 4.0 * x[i - 1] * (1.0 - x[i - 1])  # chaotic logistic map
    >>> le = lyapunov_exponents(x, emb_dim=6, matrix_dim=2, tau=1.0)
    >>> le.shape, bool(le[0] > 0)
    ((2,), True)
    """
    if not isinstance(decimate, Integral) or decimate < 1:
        raise ValueError(f"decimate must be a positive int, got {decimate!r}.")
    if matrix_dim < 2 or (emb_dim - 1) % (matrix_dim - 1) != 0:
        raise ValueError(
            f"emb_dim - 1 must be divisible by matrix_dim - 1 (and matrix_dim >= 2); got "
            f"emb_dim={emb_dim}, matrix_dim={matrix_dim}."
        )
    Y = check_array(trajectory, dtype=np.float64, ensure_2d=False)
    if Y.ndim == 2:
        return np.vstack([
            lyapunov_exponents(Y[:, j], emb_dim=emb_dim, matrix_dim=matrix_dim, tau=tau,
                               decimate=decimate, min_tsep=min_tsep, min_nb=min_nb)
            for j in range(Y.shape[1])
        ])
    nolds = import_nolds()
    series = Y[::decimate]
    min_tsep = emb_dim if min_tsep is None else min_tsep
    min_nb = min(2 * matrix_dim, matrix_dim + 4) if min_nb is None else min_nb
    needed = nolds.lyap_e_len(emb_dim=emb_dim, matrix_dim=matrix_dim, min_nb=min_nb,
                              min_tsep=min_tsep)
    if series.size < needed:
        raise ValueError(
            f"trajectory has {series.size} samples after decimate={decimate}; these settings "
            f"need at least {needed} (and many more for a stable estimate)."
        )
    return np.asarray(nolds.lyap_e(series, emb_dim=emb_dim, matrix_dim=matrix_dim,
                                   min_nb=min_nb, min_tsep=min_tsep, tau=tau * decimate))


def stability_table(trajectories, n_exponents=2, **params):
    """First Lyapunov exponents of several trajectories, side by side.

    Parameters
    ----------
    trajectories : dict of str -> array-like of shape (n_samples,)
        E.g. ``{"ground truth": y_test, "prospective": pred_a, "replay": pred_b}``
        over the same test recording.
    n_exponents : int, default=2
        Number of leading exponents reported (the paper shows λ1 and λ2).
    **params
        Passed to :func:`lyapunov_exponents`.

    Returns
    -------
    table : pandas.DataFrame
        Index: the trajectory names; columns ``lambda_1`` … ``lambda_<n_exponents>``.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(800) / 100
    >>> table = stability_table({"sine": np.sin(2 * np.pi * t),
    ...                          "noisy": np.sin(2 * np.pi * t) + 0.3 * np.sin(7.3 * t ** 1.5)})
    >>> list(table.columns)
    ['lambda_1', 'lambda_2']
    """
    rows = {}
    for name, series in trajectories.items():
        le = lyapunov_exponents(np.ravel(series), **params)
        rows[name] = {f"lambda_{i + 1}": float(v) for i, v in enumerate(le[:n_exponents])}
    return pd.DataFrame.from_dict(rows, orient="index")
