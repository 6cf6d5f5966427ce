"""Test-time input perturbation: white Gaussian noise scaled to each feature's spread.

The noise level follows the robustness experiments of Dey et al. (TMLR 2025, Experiments
section): the ratio of the noise standard deviation to that of the perturbed inputs.
"""

from numbers import Real

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import Interval
from sklearn.utils.validation import check_is_fitted, validate_data

__all__ = ["GaussianNoise"]


class GaussianNoise(TransformerMixin, BaseEstimator):
    """Add white Gaussian noise scaled to the spread of each input feature.

    ``transform`` returns ``X + E`` with ``E[:, j] ~ N(0, (level * std_j)**2)`` drawn
    independently per sample and feature, where ``std_j`` is the population standard
    deviation (``ddof=0``) of feature ``j`` **in the X passed to** :meth:`transform`.
    That is the noise level ``L`` of the paper: the ratio of the noise std to the std of
    the test inputs. Because the scale is measured on each call, transform whole test
    recordings, not single samples or tiny batches (a one-row batch has std 0 and gets
    no noise).

    Inside a :class:`~sklearn.pipeline.Pipeline` the transformer is a test-time
    perturbation: :meth:`fit_transform` (what ``Pipeline.fit`` calls) returns the
    training data unchanged unless ``perturb_fit=True``, so the model downstream is
    trained on clean data and evaluated on noisy data by ``predict``/``score``.

    Parameters
    ----------
    level : float, default=0.1
        Noise std as a multiple of each feature's std. ``0`` is the identity.
    random_state : int, RandomState instance or None, default=None
        Source of the noise. An int gives the same noise on every call with inputs of
        the same shape (reproducible evaluations); a ``RandomState`` advances between
        calls; ``None`` uses the global NumPy generator.
    perturb_fit : bool, default=False
        Whether :meth:`fit_transform` perturbs its input too (noise augmentation of the
        training data).

    Attributes
    ----------
    n_features_in_ : int
        Number of features seen during :meth:`fit`.
    feature_names_in_ : ndarray of shape (n_features_in_,)
        Names of features seen during :meth:`fit`, when ``X`` has string column names.

    See Also
    --------
    skprospective.evaluation.FGSM : Worst-case (gradient-sign) perturbation of the same kind of scale.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.linear_model import Ridge
    >>> from sklearn.pipeline import make_pipeline
    >>> from skprospective.preprocessing import GaussianNoise
    >>> rng = np.random.RandomState(0)
    >>> X = rng.normal(size=(2000, 3)) * [1.0, 10.0, 100.0]
    >>> Xn = GaussianNoise(level=0.5, random_state=0).fit(X).transform(X)
    >>> np.round((Xn - X).std(axis=0) / X.std(axis=0), 1)
    array([0.5, 0.5, 0.5])
    >>> y = X @ [1.0, 0.1, 0.01]
    >>> model = make_pipeline(GaussianNoise(level=1.0, random_state=0), Ridge()).fit(X, y)
    >>> bool(model.score(X, y) < 0.9)  # trained on clean data, scored on noisy data
    True
    """

    _parameter_constraints = {
        "level": [Interval(Real, 0, None, closed="left")],
        "random_state": ["random_state"],
        "perturb_fit": ["boolean"],
    }

    def __init__(self, level=0.1, random_state=None, perturb_fit=False):
        self.level = level
        self.random_state = random_state
        self.perturb_fit = perturb_fit

    def fit(self, X, y=None):
        """Check the input and remember its number of features.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        y : ignored

        Returns
        -------
        self : GaussianNoise
        """
        self._validate_params()
        validate_data(self, X, dtype=np.float64)
        return self

    def transform(self, X):
        """Return ``X`` plus noise of std ``level`` × the per-feature std of ``X``.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)

        Returns
        -------
        X_noisy : ndarray of shape (n_samples, n_features)
        """
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False, copy=True)
        if self.level == 0:
            return X
        rng = check_random_state(self.random_state)
        scale = self.level * X.std(axis=0)
        return X + rng.standard_normal(X.shape) * scale

    def fit_transform(self, X, y=None):
        """Fit, then return ``X`` unchanged (or perturbed when ``perturb_fit=True``).

        This is the path ``Pipeline.fit`` takes, so by default the training data of the
        downstream steps stays clean.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        y : ignored

        Returns
        -------
        X_out : ndarray of shape (n_samples, n_features)
        """
        self.fit(X, y)
        if self.perturb_fit:
            return self.transform(X)
        return validate_data(self, X, dtype=np.float64, reset=False, copy=True)
