"""Robustness sweeps: scores of fitted estimators under Gaussian noise and FGSM attacks.

These reproduce the protocol behind the robustness figure of Dey et al. (TMLR 2025):
every estimator is evaluated on the *same* perturbed inputs at each level, so the scores
are paired and can go straight into :func:`skprospective.evaluation.compare`.
"""

from numbers import Integral

import numpy as np
import pandas as pd
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_array

from .._utils import predict_with_metadata
from ..metrics import nrmse, r2, rmse
from ..preprocessing import GaussianNoise
from ._fgsm import FGSM

__all__ = ["fgsm_sweep", "noise_sweep", "plot_robustness"]

_METRICS = {"r2": r2, "rmse": rmse, "nrmse": nrmse}


def _check_inputs(estimators, X, y):
    if not isinstance(estimators, dict) or not estimators:
        raise ValueError("estimators must be a non-empty dict mapping a name to a fitted estimator.")
    X = check_array(X, dtype=np.float64)
    y = check_array(y, dtype=np.float64, ensure_2d=False)
    if X.shape[0] != y.shape[0]:
        raise ValueError(f"X and y have different numbers of samples: {X.shape[0]} and {y.shape[0]}.")
    return X, y


def _scores(estimator, X, y, task, sequence):
    pred = predict_with_metadata(estimator, X, task, sequence).reshape(y.shape)
    return {name: fn(y, pred) for name, fn in _METRICS.items()}


def noise_sweep(
    estimators,
    X,
    y,
    levels=(0.0, 0.1, 0.25, 0.5, 1.0),
    *,
    task=None,
    sequence=None,
    n_repeats=5,
    random_state=None,
):
    """Score fitted estimators on inputs with white Gaussian noise of increasing level.

    At each level ``L`` and repeat ``r`` one noise realisation is drawn with
    :class:`~skprospective.preprocessing.GaussianNoise` (per-feature noise std = ``L`` ×
    std of ``X``) and **every estimator is scored on that same noisy X**, so the rows of
    two estimators are paired by ``(level, repeat)``. Level 0 is scored once and
    repeated in the frame.

    Parameters
    ----------
    estimators : dict of str -> fitted estimator
        Models to compare; each needs ``predict(X[, task=..., sequence=...])``.
    X : array-like of shape (n_samples, n_features)
        Clean, time-ordered test inputs.
    y : array-like of shape (n_samples,) or (n_samples, n_outputs)
        True targets.
    levels : sequence of float, default=(0.0, 0.1, 0.25, 0.5, 1.0)
        Noise levels ``L`` (the paper's ratio of noise std to input std).
    task, sequence : default=None
        Passed to ``predict`` when given (a task label or per-sample array; trial ids).
    n_repeats : int, default=5
        Noise realisations per level.
    random_state : int, RandomState instance or None, default=None
        Seeds the noise realisations.

    Returns
    -------
    frame : pandas.DataFrame
        One row per estimator, level and repeat, with columns ``estimator``, ``level``,
        ``repeat``, ``r2``, ``rmse``, ``nrmse``.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.linear_model import Ridge
    >>> rng = np.random.RandomState(0)
    >>> X = rng.normal(size=(500, 3))
    >>> y = X @ [1.0, -1.0, 0.5]
    >>> frame = noise_sweep({"ridge": Ridge().fit(X, y)}, X, y, levels=[0, 0.5],
    ...                     n_repeats=2, random_state=0)
    >>> frame.groupby("level")["r2"].mean().round(2).tolist()
    [1.0, 0.77]
    """
    X, y = _check_inputs(estimators, X, y)
    if not isinstance(n_repeats, Integral) or n_repeats < 1:
        raise ValueError(f"n_repeats must be a positive int, got {n_repeats!r}.")
    rng = check_random_state(random_state)
    rows = []
    for level in levels:
        seeds = rng.randint(np.iinfo(np.int32).max, size=n_repeats)
        clean = {}
        for repeat, seed in enumerate(seeds):
            if level == 0 and clean:
                scores = clean  # level 0 is deterministic: score once
            else:
                Xp = GaussianNoise(level=level, random_state=seed).fit(X).transform(X)
                scores = {
                    name: _scores(est, Xp, y, task, sequence) for name, est in estimators.items()
                }
                if level == 0:
                    clean = scores
            for name, s in scores.items():
                rows.append({"estimator": name, "level": float(level), "repeat": repeat, **s})
    return pd.DataFrame(rows)


def fgsm_sweep(
    estimators,
    X,
    y,
    taus=(0.0, 0.05, 0.1, 0.2),
    *,
    task=None,
    sequence=None,
    scale="std",
    control=True,
    n_repeats=1,
    random_state=None,
    **fgsm_params,
):
    """Score fitted estimators on FGSM adversarial inputs of increasing strength.

    Each estimator is attacked with its own gradient (white-box,
    :class:`~skprospective.evaluation.FGSM`); the sign pattern is computed once per
    estimator and scaled by every ``tau``. With ``control=True`` the frame also holds
    the matched control the attack must beat: the same ``tau`` with uniformly random
    signs (``attack="random_sign"``, ``n_repeats`` draws shared by all estimators).

    Parameters
    ----------
    estimators : dict of str -> fitted estimator
    X : array-like of shape (n_samples, n_features)
        Clean, time-ordered test inputs.
    y : array-like of shape (n_samples,) or (n_samples, n_outputs)
    taus : sequence of float, default=(0.0, 0.05, 0.1, 0.2)
        Attack strengths, in units of per-feature std of ``X`` (``scale="std"``) or raw
        units (``scale="raw"``).
    task, sequence : default=None
        Passed to the attack and to ``predict`` when given.
    scale : {"std", "raw"}, default="std"
    control : bool, default=True
        Add random-sign rows.
    n_repeats : int, default=1
        Random-sign draws per ``tau`` (the FGSM attack itself is deterministic).
    random_state : int, RandomState instance or None, default=None
        Seeds the random signs.
    **fgsm_params
        Further :class:`~skprospective.evaluation.FGSM` parameters (``method``,
        ``window``, ``eps``).

    Returns
    -------
    frame : pandas.DataFrame
        Columns ``estimator``, ``attack`` (``"fgsm"`` or ``"random_sign"``), ``tau``,
        ``repeat``, ``r2``, ``rmse``, ``nrmse``.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.linear_model import Ridge
    >>> rng = np.random.RandomState(0)
    >>> X = rng.normal(size=(500, 3))
    >>> y = X @ [1.0, -1.0, 0.5]
    >>> frame = fgsm_sweep({"ridge": Ridge().fit(X, y)}, X, y, taus=[0, 0.3], random_state=0)
    >>> table = frame.pivot_table(index="tau", columns="attack", values="r2")
    >>> bool(table.loc[0.3, "fgsm"] < table.loc[0.3, "random_sign"] < table.loc[0.0, "fgsm"])
    True
    """
    X, y = _check_inputs(estimators, X, y)
    if scale not in ("std", "raw"):
        raise ValueError(f"scale must be 'std' or 'raw', got {scale!r}.")
    unit = X.std(axis=0) if scale == "std" else np.ones(X.shape[1])
    rng = check_random_state(random_state)
    sign_draws = [rng.choice([-1.0, 1.0], size=X.shape) for _ in range(n_repeats)] if control else []
    rows = []
    for name, est in estimators.items():
        # The sign pattern does not depend on tau, so one gradient serves the whole sweep.
        attack = FGSM(est, tau=1.0, task=task, scale=scale, **fgsm_params)
        signs = np.sign(attack.gradient(X, y, sequence=sequence))
        for tau in taus:
            runs = [("fgsm", 0, signs)] + [("random_sign", r, s) for r, s in enumerate(sign_draws)]
            for kind, repeat, pattern in runs:
                Xp = X + float(tau) * unit * pattern if tau else X
                rows.append({
                    "estimator": name, "attack": kind, "tau": float(tau), "repeat": repeat,
                    **_scores(est, Xp, y, task, sequence),
                })
    return pd.DataFrame(rows)


def plot_robustness(frame, *, x=None, metric="r2", hue="estimator", attack="fgsm", ax=None):
    """Plot a score against perturbation strength: mean line and ± std band over repeats.

    Parameters
    ----------
    frame : pandas.DataFrame
        Output of :func:`noise_sweep` or :func:`fgsm_sweep`.
    x : str, default=None
        Column on the horizontal axis; ``None`` picks ``"level"`` or ``"tau"``.
    metric : str, default="r2"
        Column on the vertical axis.
    hue : str, default="estimator"
        One line per value of this column.
    attack : str or None, default="fgsm"
        For FGSM frames, which ``attack`` rows to draw (``None``: every attack, drawn
        dashed for the random-sign control).
    ax : matplotlib Axes, default=None
        Axes to draw on; a new figure when ``None``.

    Returns
    -------
    ax : matplotlib Axes

    Examples
    --------
    >>> import pandas as pd
    >>> frame = pd.DataFrame({"estimator": ["a", "a", "b", "b"], "level": [0, 1, 0, 1],
    ...                       "repeat": 0, "r2": [0.9, 0.5, 0.9, 0.7]})
    >>> ax = plot_robustness(frame)
    >>> [line.get_label() for line in ax.get_lines()]
    ['a', 'b']
    """
    import matplotlib.pyplot as plt  # lazily: importing the package must not need a display

    if x is None:
        x = "level" if "level" in frame else "tau"
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 3.5))
    if "attack" in frame and attack is not None:
        frame = frame[frame["attack"] == attack]
    groups = [hue, "attack"] if "attack" in frame and attack is None else [hue]
    for key, part in frame.groupby(groups, sort=False):
        key = key if isinstance(key, tuple) else (key,)
        stats = part.groupby(x)[metric].agg(["mean", "std"]).fillna(0.0)
        label = " / ".join(str(k) for k in key)
        style = "--" if "random_sign" in key else "-"
        (line,) = ax.plot(stats.index, stats["mean"], style, marker="o", ms=4, label=label)
        ax.fill_between(stats.index, stats["mean"] - stats["std"], stats["mean"] + stats["std"],
                        color=line.get_color(), alpha=0.2, lw=0)
    ax.set_xlabel({"level": "noise level L", "tau": "FGSM strength τ"}.get(x, x))
    ax.set_ylabel({"r2": "R²"}.get(metric, metric))
    ax.legend(frameon=False)
    return ax
