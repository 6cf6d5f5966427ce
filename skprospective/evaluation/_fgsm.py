"""FGSM: the fast gradient sign attack on a fitted regressor's raw input samples.

The attack of the robustness experiments of Dey et al. (TMLR 2025, appendix on
adversarial perturbations); its strength is expressed, like the Gaussian noise level,
relative to the per-feature standard deviation of the perturbed inputs.
"""

from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator
from sklearn.utils._param_validation import HasMethods, Interval, StrOptions
from sklearn.utils.validation import check_array, check_is_fitted

from .._utils import predict_with_metadata

__all__ = ["FGSM"]


def _resolve_window(estimator, window):
    """Receptive field (in samples) of ``estimator``'s predictions, for finite differences."""
    if window is not None:
        return int(window)
    candidates = [estimator]
    steps = getattr(estimator, "steps", None)
    if steps is not None:  # Pipeline: the widest windowing step bounds the receptive field
        candidates += [step for _, step in steps if step not in (None, "passthrough")]
    found = [
        int(c.window) for c in candidates if isinstance(getattr(c, "window", None), Integral)
    ]
    return max(found) if found else 1


def _sample_losses(Y, pred):
    """Squared error of each sample, summed over outputs."""
    return ((pred.reshape(Y.shape) - Y) ** 2).sum(axis=1)


def _finite_difference_gradient(estimator, X, Y, *, task, sequence, window, eps):
    """Central-difference gradient of the summed squared error w.r.t. each raw sample.

    Prediction ``k`` of a causal model with receptive field ``window`` depends only on
    samples ``k - window + 1 ... k``. Perturbing every ``window``-th sample at once is
    therefore unambiguous: each prediction sees at most one perturbed sample, and the
    loss change of predictions ``r ... r + window - 1`` is attributed to sample ``r``.
    This costs ``2 * window * n_features`` calls to ``predict`` instead of
    ``2 * n_samples * n_features``. For a linear model the loss is quadratic in ``X``,
    so central differences are exact for any step.
    """
    n_samples, n_features = X.shape
    std = X.std(axis=0)
    step = eps * np.where(std > 0, std, 1.0)
    grad = np.zeros_like(X)
    positions = np.arange(n_samples)
    for offset in range(min(window, n_samples)):
        rows = positions[offset::window]
        # Block index of each prediction = which perturbed row lies in its window.
        affected = positions >= offset
        owner = (positions[affected] - offset) // window
        for j in range(n_features):
            X_plus, X_minus = X.copy(), X.copy()
            X_plus[rows, j] += step[j]
            X_minus[rows, j] -= step[j]
            delta = _sample_losses(Y, predict_with_metadata(estimator, X_plus, task, sequence))
            delta -= _sample_losses(Y, predict_with_metadata(estimator, X_minus, task, sequence))
            grad[rows, j] = np.bincount(
                owner, weights=delta[affected], minlength=rows.size
            ) / (2.0 * step[j])
    return grad


class FGSM(BaseEstimator):
    """Fast Gradient Sign Method attack on a fitted regressor's raw input samples.

    The adversarial input is ``x' = x + tau * s * sign(grad_x J)`` (Goodfellow et al.
    2015; the appendix of Dey et al. 2025), where ``J`` is the summed squared error of
    the estimator's predictions against ``y`` and ``s`` is the per-feature std of the
    ``X`` being perturbed (``scale="std"``, the default: ``tau`` is in units of input
    standard deviations, like :class:`~skprospective.preprocessing.GaussianNoise`'s level and like an attack on
    standardised inputs) or ``1`` (``scale="raw"``: ``tau`` in the input's own units).
    ``tau=0`` is the identity; samples whose gradient is exactly zero are not moved.

    The gradient is taken with respect to the **raw time-ordered samples**, not the
    windows: every raw sample appears in up to ``window`` causal windows and receives
    the sum of the gradients of all of them. One perturbed recording is therefore
    consistent — each sample has a single perturbed value, as a corrupted sensor stream
    would have — and the attack cannot perturb the same sample differently in
    different windows.

    Two ways to get that gradient (``method``):

    - ``"gradient"``: the estimator's own ``input_gradient(X, y, task=..., sequence=...)``
      (the deep estimators of this package, exact autograd through their windows);
    - ``"finite_difference"``: a black-box fallback for any estimator with ``predict``,
      such as ``make_pipeline(CausalWindows(16), StandardScaler(), Ridge())``: central
      differences of the loss with step ``eps * std_j``, assuming each prediction depends
      only on the last ``window`` samples (true for :class:`~skprospective.preprocessing.CausalWindows` pipelines).
      It is exact for linear models. For piecewise-constant models (trees, forests) the
      gradient is zero almost everywhere; use a larger ``eps`` to get a secant direction
      at the attack scale.

    ``"auto"`` picks ``"gradient"`` when the estimator has ``input_gradient``.

    Parameters
    ----------
    estimator : fitted estimator with ``predict``
        The model under attack.
    tau : float, default=0.1
        Attack strength, in units given by ``scale``.
    task : object, default=None
        Task label passed to the estimator (can be overridden per call).
    scale : {"std", "raw"}, default="std"
        Unit of ``tau``: per-feature std of the perturbed ``X``, or raw input units.
    method : {"auto", "gradient", "finite_difference"}, default="auto"
        How the input gradient is computed (see above).
    window : int, default=None
        Receptive field in samples for ``"finite_difference"``. ``None`` reads the
        ``window`` attribute of the estimator or of its pipeline steps, and falls back to
        1 (a per-sample model) when there is none.
    eps : float, default=1e-3
        Finite-difference step, as a fraction of each feature's std.

    Attributes
    ----------
    n_features_in_ : int
        Number of features seen by :meth:`fit`.
    method_ : str
        The gradient method resolved by :meth:`fit` (``"gradient"`` or
        ``"finite_difference"``).
    window_ : int
        Receptive field used for finite differences.

    See Also
    --------
    skprospective.preprocessing.GaussianNoise : Random perturbation of the same kind of scale.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.linear_model import Ridge
    >>> from sklearn.pipeline import make_pipeline
    >>> from sklearn.preprocessing import StandardScaler
    >>> from skprospective.preprocessing import CausalWindows
    >>> from skprospective.evaluation import FGSM
    >>> t = np.arange(600) / 100
    >>> X = np.c_[np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)]
    >>> y = np.sin(2 * np.pi * t + 0.3)
    >>> model = make_pipeline(CausalWindows(window=8), StandardScaler(), Ridge()).fit(X, y)
    >>> attack = FGSM(model, tau=0.2)
    >>> X_adv = attack.perturb(X, y)
    >>> X_adv.shape
    (600, 2)
    >>> bool(model.score(X_adv, y) < model.score(X, y))
    True
    >>> np.array_equal(FGSM(model, tau=0.0).perturb(X, y), X)
    True
    """

    _parameter_constraints = {
        "estimator": [HasMethods(["predict"])],
        "tau": [Interval(Real, 0, None, closed="left")],
        "task": "no_validation",
        "scale": [StrOptions({"std", "raw"})],
        "method": [StrOptions({"auto", "gradient", "finite_difference"})],
        "window": [Interval(Integral, 1, None, closed="left"), None],
        "eps": [Interval(Real, 0, None, closed="neither")],
    }

    def __init__(
        self,
        estimator,
        tau=0.1,
        task=None,
        *,
        scale="std",
        method="auto",
        window=None,
        eps=1e-3,
    ):
        self.estimator = estimator
        self.tau = tau
        self.task = task
        self.scale = scale
        self.method = method
        self.window = window
        self.eps = eps

    def _resolve(self):
        self._validate_params()
        check_is_fitted(self.estimator)
        method = self.method
        if method == "auto":
            has_grad = callable(getattr(self.estimator, "input_gradient", None))
            method = "gradient" if has_grad else "finite_difference"
        elif method == "gradient" and not callable(getattr(self.estimator, "input_gradient", None)):
            raise ValueError(
                f"method='gradient' needs an estimator with input_gradient(X, y, task, "
                f"sequence); {type(self.estimator).__name__} has none. Use "
                "method='finite_difference' (or 'auto')."
            )
        return method, _resolve_window(self.estimator, self.window)

    def _check_Xy(self, X, y):
        X = check_array(X, dtype=np.float64)
        y = check_array(y, dtype=np.float64, ensure_2d=False)
        if y.shape[0] != X.shape[0]:
            raise ValueError(
                f"X and y have different numbers of samples: {X.shape[0]} and {y.shape[0]}."
            )
        return X, y

    def fit(self, X, y=None):
        """Check parameters and the attacked estimator; nothing is learned.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        y : ignored

        Returns
        -------
        self : FGSM
        """
        self.method_, self.window_ = self._resolve()
        self.n_features_in_ = check_array(X, dtype=np.float64).shape[1]
        return self

    def gradient(self, X, y, task=None, sequence=None):
        """Gradient of the summed squared error with respect to each raw sample.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered raw inputs.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
        task : object, default=None
            Overrides the ``task`` given at construction.
        sequence : array-like of shape (n_samples,), default=None
            Per-sample trial id, passed to the estimator.

        Returns
        -------
        grad : ndarray of shape (n_samples, n_features)
        """
        method, window = self._resolve()
        X, y = self._check_Xy(X, y)
        task = self.task if task is None else task
        if method == "gradient":
            grad = self.estimator.input_gradient(X, y, task=task, sequence=sequence)
            grad = np.asarray(grad, dtype=np.float64)
            if grad.shape != X.shape:
                raise ValueError(
                    f"input_gradient returned shape {grad.shape}, expected {X.shape}."
                )
            return grad
        Y = y.reshape(y.shape[0], -1)
        return _finite_difference_gradient(
            self.estimator, X, Y, task=task, sequence=sequence, window=window, eps=self.eps
        )

    def perturb(self, X, y, task=None, sequence=None):
        """Return the adversarial inputs ``X + tau * scale * sign(gradient)``.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered raw inputs.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            True targets (the attack increases the error against them).
        task : object, default=None
            Overrides the ``task`` given at construction.
        sequence : array-like of shape (n_samples,), default=None
            Per-sample trial id, passed to the estimator.

        Returns
        -------
        X_adv : ndarray of shape (n_samples, n_features)
        """
        self._validate_params()
        X, y = self._check_Xy(X, y)
        if self.tau == 0:
            return X.copy()
        step = self.tau * (X.std(axis=0) if self.scale == "std" else 1.0)
        return X + step * np.sign(self.gradient(X, y, task=task, sequence=sequence))

    def fit_transform(self, X, y, task=None, sequence=None):
        """:meth:`fit` then :meth:`perturb` (the attack needs ``y``).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
        task : object, default=None
        sequence : array-like of shape (n_samples,), default=None

        Returns
        -------
        X_adv : ndarray of shape (n_samples, n_features)
        """
        return self.fit(X, y).perturb(X, y, task=task, sequence=sequence)
