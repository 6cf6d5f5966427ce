"""Causal windowing: the one implementation used by the transformer and the deep estimators."""

from numbers import Integral

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils._param_validation import Interval
from sklearn.utils.validation import check_is_fitted, validate_data


def segment_starts(n_samples, sequence=None):
    """Index of the first sample of the contiguous segment each sample belongs to.

    Parameters
    ----------
    n_samples : int
        Number of time-ordered samples.
    sequence : array-like of shape (n_samples,), default=None
        Per-sample trial id. A new segment starts wherever the id changes, so
        windows never reach back across a trial boundary. ``None`` means one
        continuous recording.

    Returns
    -------
    starts : ndarray of shape (n_samples,), dtype int64

    Examples
    --------
    >>> segment_starts(5, sequence=["a", "a", "b", "b", "b"])
    array([0, 0, 2, 2, 2])
    """
    if sequence is None:
        return np.zeros(n_samples, dtype=np.int64)
    sequence = np.asarray(sequence)
    if sequence.shape != (n_samples,):
        raise ValueError(
            f"sequence must have shape ({n_samples},) to match X, got {sequence.shape}."
        )
    change = np.ones(n_samples, dtype=bool)
    change[1:] = sequence[1:] != sequence[:-1]
    first = np.flatnonzero(change)
    return first[np.cumsum(change) - 1].astype(np.int64)


def causal_window_indices(n_samples, window, sequence=None):
    """Row indices of each sample's causal window, oldest first.

    Window ``i`` holds samples ``i - window + 1 ... i``; positions before the
    start of the sample's segment repeat the segment's first sample (left-edge
    padding), so the output keeps ``n_samples`` rows.

    Parameters
    ----------
    n_samples : int
    window : int
    sequence : array-like of shape (n_samples,), default=None

    Returns
    -------
    indices : ndarray of shape (n_samples, window), dtype int64

    Examples
    --------
    >>> causal_window_indices(4, 3)
    array([[0, 0, 0],
           [0, 0, 1],
           [0, 1, 2],
           [1, 2, 3]])
    >>> causal_window_indices(4, 2, sequence=[0, 0, 1, 1])
    array([[0, 0],
           [0, 1],
           [2, 2],
           [2, 3]])
    """
    starts = segment_starts(n_samples, sequence)
    offsets = np.arange(-(window - 1), 1, dtype=np.int64)
    indices = np.arange(n_samples, dtype=np.int64)[:, None] + offsets[None, :]
    return np.maximum(indices, starts[:, None])


def causal_windows(X, window, sequence=None):
    """3-D causal windows ``(n_samples, window, n_features)`` of a time-ordered array.

    The deep estimators' windows; :class:`CausalWindows` is the same array flattened.

    Parameters
    ----------
    X : array-like of shape (n_samples, n_features)
        Time-ordered samples.
    window : int
        Samples per window.
    sequence : array-like of shape (n_samples,), default=None
        Per-sample trial id; windows never reach back across a change.

    Returns
    -------
    windows : ndarray of shape (n_samples, window, n_features)
        Window ``i`` holds samples ``i - window + 1 ... i``, oldest first.

    Examples
    --------
    >>> import numpy as np
    >>> causal_windows(np.arange(3.0)[:, None], 2)[:, :, 0]
    array([[0., 0.],
           [0., 1.],
           [1., 2.]])
    """
    X = np.asarray(X)
    return X[causal_window_indices(X.shape[0], window, sequence)]


class CausalWindows(TransformerMixin, BaseEstimator):
    """Lagged features from a time-ordered series, keeping one row per sample.

    Row ``i`` of the output is the concatenation of samples ``i - window + 1``
    up to ``i`` (oldest first, features innermost), so column
    ``lag * n_features + j`` is feature ``j`` at ``window - 1 - lag`` steps in
    the past. Positions before the first sample (or before the start of the
    sample's trial when ``sequence`` is given) repeat that first sample. Only
    past and present samples enter a row, so the transformer is safe in front
    of any regressor in a :class:`~sklearn.pipeline.Pipeline`.

    Parameters
    ----------
    window : int, default=16
        Number of time steps in each window (1 returns the input unchanged).

    Attributes
    ----------
    n_features_in_ : int
        Number of features seen during :meth:`fit`.
    feature_names_in_ : ndarray of shape (n_features_in_,)
        Names of features seen during :meth:`fit`, when ``X`` has string column names.

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective.preprocessing import CausalWindows
    >>> X = np.arange(8.0).reshape(4, 2)
    >>> CausalWindows(window=2).fit_transform(X)
    array([[0., 1., 0., 1.],
           [0., 1., 2., 3.],
           [2., 3., 4., 5.],
           [4., 5., 6., 7.]])
    """

    _parameter_constraints = {"window": [Interval(Integral, 1, None, closed="left")]}

    def __init__(self, window=16):
        self.window = window

    def fit(self, X, y=None, sequence=None):
        """Check the input and remember its number of features.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        y : ignored
        sequence : ignored
            Accepted so that ``sequence`` can be routed to :meth:`fit` too.

        Returns
        -------
        self : CausalWindows
        """
        self._validate_params()
        validate_data(self, X, dtype=np.float64, ensure_all_finite=False)
        return self

    def transform(self, X, sequence=None):
        """Turn ``X`` into causal lagged features.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        sequence : array-like of shape (n_samples,), default=None
            Per-sample trial id; no window crosses a change of id.

        Returns
        -------
        X_windows : ndarray of shape (n_samples, window * n_features)
        """
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False, ensure_all_finite=False)
        return causal_windows(X, self.window, sequence).reshape(X.shape[0], -1)

    def get_feature_names_out(self, input_features=None):
        """Names ``<feature>_lag<k>`` for each output column (lag 0 is the present).

        Parameters
        ----------
        input_features : array-like of str, default=None
            Input feature names; by default ``feature_names_in_`` or ``x0, x1, ...``.

        Returns
        -------
        names : ndarray of str of shape (n_features_in_ * window,)
            Output column names, oldest lag first.
        """
        check_is_fitted(self)
        if input_features is None:
            input_features = getattr(
                self, "feature_names_in_", [f"x{j}" for j in range(self.n_features_in_)]
            )
        return np.asarray(
            [f"{name}_lag{lag}" for lag in range(self.window - 1, -1, -1) for name in input_features],
            dtype=object,
        )

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True
        return tags
