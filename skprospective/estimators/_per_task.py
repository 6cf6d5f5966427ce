"""PerTaskRegressor: one classic regressor per task on causal windows (the per-task floor)."""

from numbers import Integral

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, clone
from sklearn.utils._param_validation import HasMethods, Interval
from sklearn.utils.validation import check_is_fitted, validate_data

from .._utils import ordered_unique
from ..metrics import r2
from ..preprocessing import causal_windows
from ._validation import check_sequence, task_array


class PerTaskRegressor(RegressorMixin, BaseEstimator):
    """A separate clone of ``estimator`` for every task, on flattened causal windows.

    The obvious classic alternative to a continual model: nothing is shared between
    tasks, so nothing is forgotten, and every task needs its label at prediction time.
    Each sample's input is its causal window of ``window`` samples (trial boundaries
    respected, as for the deep estimators), flattened, so a per-task
    ``make_pipeline(StandardScaler(), Ridge())`` or random forest sees exactly the
    windows a :class:`TaskIncrementalRegressor` with the same ``window`` sees.

    Parameters
    ----------
    estimator : regressor
        Cloned for every task (e.g. ``make_pipeline(StandardScaler(), Ridge())``).
    window : int, default=32
        Length of the causal window.

    Attributes
    ----------
    estimators_ : dict
        Task label -> the fitted clone.
    tasks_ : list
        Task labels in the order they were first fitted.
    n_features_in_ : int
        Number of sensor channels.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.linear_model import Ridge
    >>> from skprospective.estimators import PerTaskRegressor
    >>> t = np.arange(400) / 100
    >>> X = np.c_[np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)]
    >>> y = np.r_[X[:200, 0], 3 * X[200:, 1]]
    >>> task = np.repeat(["a", "b"], 200)
    >>> est = PerTaskRegressor(Ridge(alpha=1e-3), window=4).fit(X, y, task=task)
    >>> est.tasks_, round(est.score(X, y, task=task), 3)
    (['a', 'b'], 1.0)
    """

    _parameter_constraints = {
        "estimator": [HasMethods(["fit", "predict"])],
        "window": [Interval(Integral, 1, None, closed="left")],
    }

    def __init__(self, estimator, window=32):
        self.estimator = estimator
        self.window = window

    def fit(self, X, y, task=None, sequence=None):
        """Fit one clone per task, from scratch.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Joint angle(s).
        task : label or array-like of shape (n_samples,), default=None
            Task of each sample (None: a single task ``0``).
        sequence : array-like of shape (n_samples,), default=None
            Trial id of each sample; windows never cross a change of id.

        Returns
        -------
        self : PerTaskRegressor
            The fitted estimator.
        """
        for name in ("estimators_", "tasks_"):
            if hasattr(self, name):
                delattr(self, name)
        return self.partial_fit(X, y, task=task, sequence=sequence)

    def partial_fit(self, X, y, task=None, sequence=None):
        """Fit (or refit) the clones of the tasks in ``task``; other tasks are kept.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Joint angle(s).
        task : label or array-like of shape (n_samples,), default=None
            Task of each sample (None: a single task ``0``).
        sequence : array-like of shape (n_samples,), default=None
            Trial id of each sample.

        Returns
        -------
        self : PerTaskRegressor
            The updated estimator.
        """
        first = not hasattr(self, "estimators_")
        if first:
            self._validate_params()
        X, y = validate_data(self, X, y, reset=first, multi_output=True, y_numeric=True,
                             dtype=np.float64)
        tasks = task_array(task, len(X))
        windows = self._windows(X, sequence)
        fitted = {}
        for label in ordered_unique(tasks):
            rows = tasks == label
            fitted[label] = clone(self.estimator).fit(windows[rows], y[rows])
        if first:
            self.estimators_, self.tasks_ = {}, []
        self.estimators_.update(fitted)
        self.tasks_ += [label for label in fitted if label not in self.tasks_]
        return self

    def predict(self, X, task=None, sequence=None):
        """Predict each sample with the clone of its task.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        task : label or array-like of shape (n_samples,), default=None
            Task of each sample; may be None only after a single task.
        sequence : array-like of shape (n_samples,), default=None
            Trial id of each sample.

        Returns
        -------
        y_pred : ndarray of shape (n_samples,) or (n_samples, n_outputs)
            Predicted joint angle(s).
        """
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        if task is None:
            if len(self.tasks_) != 1:
                raise ValueError(f"This estimator learned {len(self.tasks_)} tasks "
                                 f"{self.tasks_}; pass task= to choose the model.")
            task = self.tasks_[0]
        tasks = task_array(task, len(X))
        unknown = [label for label in ordered_unique(tasks) if label not in self.estimators_]
        if unknown:
            raise ValueError(f"Unknown task(s) {unknown}; the estimator knows {self.tasks_}.")
        windows = self._windows(X, sequence)
        out = None
        for label in ordered_unique(tasks):
            rows = tasks == label
            part = np.asarray(self.estimators_[label].predict(windows[rows]), dtype=np.float64)
            if out is None:
                out = np.empty((len(X), *part.shape[1:]))
            out[rows] = part
        return out

    def score(self, X, y, task=None, sequence=None, sample_weight=None):
        """R² of :meth:`predict` over all samples.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            True joint angle(s).
        task : label or array-like of shape (n_samples,), default=None
            See :meth:`predict`.
        sequence : array-like of shape (n_samples,), default=None
            See :meth:`predict`.
        sample_weight : None
            Not supported; must be None.

        Returns
        -------
        score : float
            R² over all samples.
        """
        if sample_weight is not None:
            raise ValueError("sample_weight is not supported.")
        return r2(y, self.predict(X, task=task, sequence=sequence))

    def _windows(self, X, sequence):
        sequence = check_sequence(sequence, len(X))
        return causal_windows(X, self.window, sequence).reshape(len(X), -1)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        return tags
