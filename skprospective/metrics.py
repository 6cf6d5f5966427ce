"""Regression and continual-learning metrics shared by every part of the toolkit.

All scores are computed over *all* predictions of an evaluation at once (never as a
mean of per-batch scores).
"""

import numpy as np
from sklearn.metrics import mean_squared_error, r2_score
from sklearn.utils.metadata_routing import _MetadataRequester

from ._utils import predict_with_metadata

__all__ = [
    "TaskScorer",
    "backward_transfer",
    "forgetting_ratio",
    "neg_nrmse_scorer",
    "neg_rmse_scorer",
    "nrmse",
    "r2",
    "r2_scorer",
    "rmse",
]


def r2(y_true, y_pred, *, multioutput="uniform_average"):
    """Coefficient of determination over all samples (``sklearn.metrics.r2_score``).

    Parameters
    ----------
    y_true : array-like of shape (n_samples,) or (n_samples, n_outputs)
        True joint angles.
    y_pred : array-like of the same shape as ``y_true``
        Predicted joint angles.
    multioutput : {"uniform_average", "raw_values", "variance_weighted"}, \
            default="uniform_average"
        How the outputs of a multi-output target are combined, as in
        :func:`sklearn.metrics.r2_score`.

    Returns
    -------
    score : float
        1 for a perfect prediction, 0 for predicting the mean, negative when worse.

    Examples
    --------
    >>> r2([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    1.0
    """
    return float(r2_score(y_true, y_pred, multioutput=multioutput))


def rmse(y_true, y_pred):
    """Root mean squared error, averaged over outputs.

    Parameters
    ----------
    y_true : array-like of shape (n_samples,) or (n_samples, n_outputs)
        True joint angles.
    y_pred : array-like of the same shape as ``y_true``
        Predicted joint angles.

    Returns
    -------
    error : float
        In the target's units (degrees for joint angles).

    Examples
    --------
    >>> rmse([0.0, 0.0], [3.0, -3.0])
    3.0
    """
    return float(np.sqrt(mean_squared_error(y_true, y_pred)))


def nrmse(y_true, y_pred):
    """RMSE divided by the range (max - min) of the true target, per output, then averaged.

    The range normalisation is the usual reading for joint-angle trajectories: an NRMSE
    of 0.05 is an error of 5 % of the joint's range of motion in that recording.

    Parameters
    ----------
    y_true : array-like of shape (n_samples,) or (n_samples, n_outputs)
        True joint angles.
    y_pred : array-like of the same shape as ``y_true``
        Predicted joint angles.

    Returns
    -------
    error : float
        Unitless; outputs whose true target is constant are left out of the average.

    Examples
    --------
    >>> nrmse([0.0, 10.0], [1.0, 9.0])
    0.1
    """
    y_true = np.asarray(y_true, dtype=float)
    y_pred = np.asarray(y_pred, dtype=float)
    if y_true.ndim == 1:
        y_true, y_pred = y_true[:, None], y_pred[:, None]
    err = np.sqrt(np.mean((y_true - y_pred) ** 2, axis=0))
    span = np.ptp(y_true, axis=0)
    span = np.where(span > 0, span, np.nan)
    return float(np.nanmean(err / span))


class TaskScorer(_MetadataRequester):
    """A ``scoring=`` callable that passes ``task`` and ``sequence`` on to ``predict``.

    scikit-learn's own scorers send metadata to the metric, not to ``predict``;
    a task-incremental model needs the task at prediction time. With metadata
    routing enabled, ``task`` and ``sequence`` are requested by default. Estimators
    whose ``predict`` takes neither (plain pipelines) are scored without them.

    Parameters
    ----------
    metric : callable
        ``metric(y_true, y_pred) -> float``, e.g. :func:`r2` or :func:`rmse`.
    greater_is_better : bool, default=True
        If False the score is negated, as scikit-learn expects of losses.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.linear_model import LinearRegression
    >>> X = np.arange(10.0)[:, None]; y = 2 * X.ravel()
    >>> round(r2_scorer(LinearRegression().fit(X, y), X, y), 6)
    1.0
    """

    __metadata_request__score = {"task": True, "sequence": True}

    def __init__(self, metric, greater_is_better=True):
        self.metric = metric
        self.greater_is_better = greater_is_better

    def score(self, estimator, X, y_true, task=None, sequence=None):
        """Score ``estimator`` on ``X`` against ``y_true``.

        Parameters
        ----------
        estimator : estimator object
            A fitted regressor; ``task`` and ``sequence`` are passed to its ``predict``
            when it accepts them.
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        y_true : array-like of shape (n_samples,) or (n_samples, n_outputs)
            True joint angles.
        task : array-like of shape (n_samples,) or scalar, default=None
            Task label(s) of the samples (routed by metadata routing in searches).
        sequence : array-like of shape (n_samples,), default=None
            Trial id of each sample: causal windows never cross a change.

        Returns
        -------
        score : float
            ``metric(y_true, y_pred)``, negated when ``greater_is_better`` is False.
        """
        try:
            y_pred = predict_with_metadata(estimator, X, task, sequence)
        except ValueError as exc:
            if task is None and "pass task=" in str(exc):
                # The usual cause: a search or cross_validate without metadata routing.
                raise ValueError(
                    f"{exc} The scorer received no task: in GridSearchCV or cross_validate, "
                    "enable metadata routing (sklearn.set_config(enable_metadata_routing="
                    "True)) and pass task= with the fit parameters (params=)."
                ) from exc
            raise
        value = self.metric(y_true, y_pred)
        return value if self.greater_is_better else -value

    def __call__(self, estimator, X, y_true, **kwargs):
        """Score as scikit-learn calls a scorer: ``scorer(estimator, X, y_true, **kwargs)``.

        Parameters
        ----------
        estimator : estimator object
            A fitted regressor.
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        y_true : array-like of shape (n_samples,) or (n_samples, n_outputs)
            True joint angles.
        **kwargs : dict
            ``task`` and ``sequence``, as in :meth:`score`.

        Returns
        -------
        score : float
            See :meth:`score`.
        """
        return self.score(estimator, X, y_true, **kwargs)

    def __repr__(self):
        sign = "" if self.greater_is_better else "neg_"
        return f"TaskScorer({sign}{getattr(self.metric, '__name__', self.metric)})"


#: ``TaskScorer(r2)``: R² of ``predict(X, task=..., sequence=...)``, for ``scoring=``.
r2_scorer = TaskScorer(r2)
#: ``TaskScorer(rmse, greater_is_better=False)``: minus the RMSE, for ``scoring=``.
neg_rmse_scorer = TaskScorer(rmse, greater_is_better=False)
#: ``TaskScorer(nrmse, greater_is_better=False)``: minus the NRMSE, for ``scoring=``.
neg_nrmse_scorer = TaskScorer(nrmse, greater_is_better=False)


def _check_square(errors):
    errors = np.asarray(errors, dtype=float)
    if errors.ndim != 2 or errors.shape[0] != errors.shape[1]:
        raise ValueError(
            f"errors must be a square stage x task matrix, got shape {errors.shape}."
        )
    return errors


def backward_transfer(errors):
    """BWT(t) for t = 2..T from a stage x task error matrix (Dey et al., appendix).

    ``errors[i, j]`` is the error (e.g. RMSE) on task ``j`` after training stage ``i``
    (tasks in the order learned). BWT(t) = mean over j < t of
    ``errors[j, j] - errors[t, j]``: positive when learning task t made the earlier
    tasks better, negative when it made them worse (forgetting).

    Parameters
    ----------
    errors : array-like of shape (T, T)
        Stage x task error matrix, stages and tasks in the order learned.

    Returns
    -------
    bwt : ndarray of shape (T - 1,)
        ``bwt[t - 2]`` is BWT(t) for the 1-based task number t.

    Examples
    --------
    >>> E = [[1.0, 9.0, 9.0], [2.0, 1.0, 9.0], [3.0, 2.0, 1.0]]
    >>> backward_transfer(E)
    array([-1. , -1.5])
    """
    errors = _check_square(errors)
    diag = np.diag(errors)
    return np.array([np.mean(diag[:t] - errors[t, :t]) for t in range(1, len(errors))])


def forgetting_ratio(errors):
    """FR(t) for t = 1..T-1: relative change of task t's error by the end of training.

    FR(t) = ``(errors[T, t] - errors[t, t]) / errors[t, t]`` with ``T`` the last stage
    (Dey et al., appendix); 0 means no forgetting, 1 means the error doubled.

    Parameters
    ----------
    errors : array-like of shape (T, T)
        Stage x task error matrix, stages and tasks in the order learned.

    Returns
    -------
    fr : ndarray of shape (T - 1,)
        ``fr[t - 1]`` is FR(t) for the 1-based task number t.

    Examples
    --------
    >>> E = [[1.0, 9.0, 9.0], [2.0, 1.0, 9.0], [3.0, 2.0, 1.0]]
    >>> forgetting_ratio(E)
    array([2., 1.])
    """
    errors = _check_square(errors)
    diag = np.diag(errors)
    return (errors[-1, :-1] - diag[:-1]) / diag[:-1]
