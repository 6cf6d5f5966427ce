"""Does a dynamics model (or coupling) respond to the joint angle it is given?"""

import warnings
from dataclasses import asdict, dataclass

import numpy as np

from .._utils import safe_scale


@dataclass(frozen=True)
class DynamicsSensitivity:
    """How strongly a dynamics model (or coupling) responds to its joint-angle input.

    Errors and gains are in units of each feature's (and the angle's) standard
    deviation over the data the diagnostic was computed on. The angle typically
    drives a few channels only (the device's own sensors), so the decision uses
    the most responsive feature, not the average over all of them. Returned by
    :func:`angle_sensitivity`; the parameters are kept as attributes of the same names.

    Parameters
    ----------
    error : float
        Mean squared one-step error with the recorded angle (all features).
    error_permuted : float
        The same with the angles permuted across samples (same distribution, no
        relation to the step).
    share : float
        ``1 - error / error_permuted`` (at least 0) over all features.
    max_share : float
        The largest per-feature share: the part of a feature's scrambled-angle
        error that the true angle removes. 0 means no feature depends on the angle.
    most_responsive : int
        Index of that feature.
    gain : float
        Root-mean-square change of the predicted next sample (feature sds, over
        all features) per standard deviation of change of the angle input.
    ignores_angle : bool
        ``max_share < tolerance``.
    tolerance : float
        The threshold of ``max_share`` below which the angle counts as ignored.
    n_samples : int
        Number of transitions the diagnostic was computed on.

    Examples
    --------
    See :func:`angle_sensitivity`.
    """

    error: float
    error_permuted: float
    share: float
    max_share: float
    most_responsive: int
    gain: float
    ignores_angle: bool
    tolerance: float
    n_samples: int

    def to_dict(self):
        """The fields as a plain dict.

        Returns
        -------
        fields : dict
            Field name to value (JSON-friendly).
        """
        return asdict(self)


def angle_sensitivity(predict, x, y, x_next, *, tolerance=0.05, delta=0.1, random_state=0):
    """Diagnose whether a one-step model ``predict(x, y) -> x_next`` uses the angle ``y``.

    On open-loop recordings a model fitted to ``(x_k, y_k) -> x_{k+1}`` often learns to
    ignore ``y_k`` (the angle is already implied by ``x_k``), and then imagined samples
    do not depend on the predictor's errors. This measures it: the one-step error with
    the recorded angles against the error with the angles permuted across samples,
    feature by feature, and the response to a small change of the angle.

    Parameters
    ----------
    predict : callable
        ``predict(x, y)`` on float64 arrays ``(n, n_features)``, ``(n, n_outputs)``,
        returning ``(n, n_features)``.
    x, y, x_next : array-like
        Transitions ``(x_k, y_k, x_{k+1})``.
    tolerance : float, default=0.05
        ``ignores_angle`` when, for every feature, the true angle removes less than
        this share of the scrambled-angle error.
    delta : float, default=0.1
        Finite-difference step for ``gain``, in standard deviations of ``y``.
    random_state : int, default=0
        Seeds the permutation.

    Returns
    -------
    sensitivity : DynamicsSensitivity

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> x, y = rng.normal(size=(500, 3)), rng.normal(size=(500, 1))
    >>> x_next = x + 0.5 * y * np.array([0.0, 0.0, 1.0])  # only feature 2 follows the angle
    >>> uses = angle_sensitivity(lambda x, y: x + 0.5 * y * np.array([0.0, 0.0, 1.0]),
    ...                          x, y, x_next)
    >>> uses.ignores_angle, uses.most_responsive, round(uses.max_share, 2)
    (False, 2, 1.0)
    >>> angle_sensitivity(lambda x, y: x, x, y, x_next).ignores_angle
    True
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64).reshape(len(x), -1)
    x_next = np.asarray(x_next, dtype=np.float64)
    x_sd = safe_scale(x_next.std(axis=0))
    y_sd = safe_scale(y.std(axis=0))
    rng = np.random.default_rng(random_state)
    base = np.asarray(predict(x, y), dtype=np.float64)
    per_feature = np.mean(((base - x_next) / x_sd) ** 2, axis=0)
    permuted = np.asarray(predict(x, y[rng.permutation(len(y))]), dtype=np.float64)
    per_feature_permuted = np.mean(((permuted - x_next) / x_sd) ** 2, axis=0)
    error, error_permuted = float(per_feature.mean()), float(per_feature_permuted.mean())
    share = max(0.0, 1.0 - error / error_permuted) if error_permuted > 0 else 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        shares = np.where(per_feature_permuted > 0,
                          1.0 - per_feature / per_feature_permuted, 0.0)
    shares = np.clip(shares, 0.0, None)
    moved = np.asarray(predict(x, y + delta * y_sd), dtype=np.float64)
    gain = float(np.sqrt(np.mean(((moved - base) / x_sd / delta) ** 2)))
    return DynamicsSensitivity(
        error=error, error_permuted=error_permuted, share=float(share),
        max_share=float(shares.max()), most_responsive=int(shares.argmax()), gain=gain,
        ignores_angle=bool(shares.max() < tolerance), tolerance=float(tolerance),
        n_samples=len(x),
    )


def warn_if_ignored(sensitivity, what):
    """Warn (UserWarning) when ``sensitivity.ignores_angle``."""
    if sensitivity.ignores_angle:
        warnings.warn(
            f"{what} barely responds to the joint-angle input (for its most responsive "
            f"feature the true angle removes {100 * sensitivity.max_share:.1f}% of the one-step "
            f"error of a scrambled angle, below {100 * sensitivity.tolerance:.0f}%): the "
            "samples it imagines follow the recording whatever the predictor commands.",
            UserWarning, stacklevel=3,
        )
