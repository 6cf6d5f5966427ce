"""SeedEnsembleRegressor: the mean of continual models that differ only in their seed."""

import copy
from numbers import Integral

import numpy as np
from joblib import Parallel, delayed
from sklearn.base import BaseEstimator, RegressorMixin, clone
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import HasMethods, Interval
from sklearn.utils.validation import check_is_fitted

from ..metrics import r2
from ._task_incremental import TaskIncrementalRegressor


class SeedEnsembleRegressor(RegressorMixin, BaseEstimator):
    """The mean prediction of ``n_members`` copies of a continual estimator, one per seed.

    On short tasks a continual model's accuracy depends on its initialisation (a new
    task's head and the backbone it meets): the same data and parameters give a last-task
    R² that moves by several hundredths from one ``random_state`` to the next. Averaging
    a few members that learn the same tasks, each from its own seed, narrows that spread
    at the price of ``n_members`` times the training and about as much more per device
    step (``benchmarks/accuracy/results.md``, variant ``new0+ensemble3``, measures the
    first, ``benchmarks/ensemble_cost/results.md`` the second).

    Every member is a clone of ``estimator`` with its own ``random_state`` (drawn from
    this estimator's ``random_state``); they learn the same calls of :meth:`fit` and
    :meth:`partial_fit`. Only the first keeps the mode recogniser (the others are cloned
    with ``recognizer=None``): the recogniser reads the sensor windows, not the network,
    so one is enough, and ``task="auto"`` routes every member by its decisions.

    Parameters
    ----------
    estimator : TaskIncrementalRegressor or ProspectiveRehearsalRegressor, default=None
        The member model (cloned; never fitted itself). None: a
        ``TaskIncrementalRegressor()`` at its defaults.
    n_members : int, default=3
        Number of members.
    random_state : int, RandomState instance or None, default=None
        Draws the members' seeds: the same value gives the same members.
    n_jobs : int or None, default=None
        Members trained at once, by :class:`joblib.Parallel` (processes with its default
        backend, or whatever backend is active, e.g. Dask): None trains them one after
        another in this process. With the members' default ``n_threads="auto"`` (one
        torch thread per fit) the members are the same whatever ``n_jobs``.

    Attributes
    ----------
    members_ : list of estimators
        The fitted members, in the order their seeds were drawn.
    tasks_ : list
        Task labels in the order they were learned.
    n_features_in_ : int
        Number of sensor channels.
    feature_names_in_ : ndarray of shape (n_features_in_,)
        Column names, when ``X`` had string column names.

    See Also
    --------
    skprospective.TaskIncrementalRegressor : The member model.

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import TaskIncrementalRegressor
    >>> from skprospective.estimators import SeedEnsembleRegressor
    >>> t = np.arange(600) / 100
    >>> X = np.c_[np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)]
    >>> y = np.r_[X[:300, 0], 2 * X[300:, 1]]
    >>> task = np.repeat(["a", "b"], 300)
    >>> member = TaskIncrementalRegressor(window=4, max_epochs=2, min_steps=0)
    >>> ens = SeedEnsembleRegressor(member, n_members=2, random_state=0)
    >>> ens = ens.fit(X, y, task=task)
    >>> ens.tasks_, len(ens.members_)
    (['a', 'b'], 2)
    >>> mean = np.mean([m.predict(X, task=task) for m in ens.members_], axis=0)
    >>> bool(np.allclose(ens.predict(X, task=task), mean))
    True
    """

    _parameter_constraints = {
        "estimator": [HasMethods(["partial_fit", "predict", "predict_task_proba"]), None],
        "n_members": [Interval(Integral, 1, None, closed="left")],
        "random_state": ["random_state"],
        "n_jobs": [Integral, None],
    }

    def __init__(self, estimator=None, n_members=3, random_state=None, n_jobs=None):
        self.estimator = estimator
        self.n_members = n_members
        self.random_state = random_state
        self.n_jobs = n_jobs

    # ------------------------------------------------------------------ public API

    def fit(self, X, y, task=None, sequence=None):
        """Fit every member from scratch (each member's own ``fit``).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Joint angle(s).
        task : label or array-like of shape (n_samples,), default=None
            Task of each sample (None: a single task).
        sequence : array-like of shape (n_samples,), default=None
            Trial id of each sample; windows never cross a change of id.

        Returns
        -------
        self : SeedEnsembleRegressor
            The fitted estimator.
        """
        self._validate_params()
        self._commit(self._learn("fit", self._new_members(), X, y, task, sequence))
        return self

    def partial_fit(self, X, y, task=None, sequence=None):
        """Learn the task(s) in ``X`` on top of what every member knows.

        Either every member learns them or, when one fails (bad input, a diverged
        training), none does: the estimator is left as it was.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Joint angle(s).
        task : label or array-like of shape (n_samples,), default=None
            Task of each sample.
        sequence : array-like of shape (n_samples,), default=None
            Trial id of each sample.

        Returns
        -------
        self : SeedEnsembleRegressor
            The updated estimator.
        """
        if hasattr(self, "members_"):
            members = [copy.deepcopy(member) for member in self.members_]
        else:
            self._validate_params()
            members = self._new_members()
        self._commit(self._learn("partial_fit", members, X, y, task, sequence))
        return self

    def predict(self, X, task=None, sequence=None):
        """The members' mean prediction.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        task : label, array-like of shape (n_samples,), "auto" or "soft", default=None
            As for the member's ``predict``. ``"auto"``: every window goes to the task
            the (first member's) recogniser finds most likely, in every member;
            ``"soft"``: the members' mean predictions of each task, blended by its
            probabilities.
        sequence : array-like of shape (n_samples,), default=None
            Trial id of each sample.

        Returns
        -------
        y_pred : ndarray of shape (n_samples,) or (n_samples, n_outputs)
            Predicted joint angle(s).
        """
        check_is_fitted(self)
        if isinstance(task, str) and task == "soft":
            proba = self.predict_task_proba(X, sequence=sequence)
            out = 0.0
            for k, label in enumerate(self.tasks_):
                part = self._mean(X, label, sequence)
                out = out + part * (proba[:, k] if part.ndim == 1 else proba[:, [k]])
            return out
        if isinstance(task, str) and task == "auto":
            task = self.predict_task(X, sequence=sequence)
        return self._mean(X, task, sequence)

    def predict_task_proba(self, X, sequence=None):
        """Probability of each task for each window, from the first member's recogniser.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        sequence : array-like of shape (n_samples,), default=None
            Trial id of each sample.

        Returns
        -------
        proba : ndarray of shape (n_samples, n_tasks)
            Columns in the order of ``tasks_``.
        """
        check_is_fitted(self)
        return self.members_[0].predict_task_proba(X, sequence=sequence)

    def predict_task(self, X, sequence=None):
        """The most likely task of each window (the first member's recogniser).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        sequence : array-like of shape (n_samples,), default=None
            Trial id of each sample.

        Returns
        -------
        task : ndarray of shape (n_samples,), dtype object
            Labels from ``tasks_``.
        """
        check_is_fitted(self)
        return self.members_[0].predict_task(X, sequence=sequence)

    def score(self, X, y, task=None, sequence=None, sample_weight=None):
        """R² of :meth:`predict` over all samples.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            True joint angle(s).
        task : label, array-like, "auto" or "soft", default=None
            See :meth:`predict`.
        sequence : array-like of shape (n_samples,), default=None
            See :meth:`predict`.
        sample_weight : None
            Not supported; must be None.

        Returns
        -------
        score : float
            R² over all samples (uniform average over outputs).
        """
        if sample_weight is not None:
            raise ValueError("sample_weight is not supported.")
        return r2(y, self.predict(X, task=task, sequence=sequence))

    def input_gradient(self, X, y, task=None, sequence=None):
        """Gradient of the members' mean squared error with respect to the raw samples.

        The mean over members of each member's ``input_gradient`` (the loss of each
        member on the standardised targets), which is what
        :class:`skprospective.evaluation.FGSM` perturbs against.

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

        Returns
        -------
        grad : ndarray of shape (n_samples, n_features)
        """
        check_is_fitted(self)
        return np.mean([m.input_gradient(X, y, task=task, sequence=sequence)
                        for m in self.members_], axis=0)

    # ---------------------------------------------------------------- internals

    def _new_members(self):
        base = self.estimator if self.estimator is not None else TaskIncrementalRegressor()
        rng = check_random_state(self.random_state)
        members = []
        for i in range(self.n_members):
            # One draw per member, in order: n_members=k is the first k members of k + 1.
            seed = int(rng.randint(np.iinfo(np.int32).max))
            member = clone(base).set_params(random_state=seed)
            if i > 0 and "recognizer" in member.get_params(deep=False):
                member.set_params(recognizer=None)
            members.append(member)
        return members

    def _learn(self, method, members, X, y, task, sequence):
        """Every member's ``method`` on the same data; the learned members, in order."""
        if self.n_jobs is None:
            return [getattr(m, method)(X, y, task=task, sequence=sequence) for m in members]
        return Parallel(n_jobs=self.n_jobs)(
            delayed(_learned)(m, method, X, y, task, sequence) for m in members)

    def _commit(self, members):
        first = members[0]
        self.members_ = members
        self.tasks_ = list(first.tasks_)
        self.n_features_in_ = first.n_features_in_
        if hasattr(first, "feature_names_in_"):
            self.feature_names_in_ = first.feature_names_in_
        elif hasattr(self, "feature_names_in_"):
            del self.feature_names_in_

    def _mean(self, X, task, sequence):
        return np.mean([m.predict(X, task=task, sequence=sequence) for m in self.members_],
                       axis=0)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        return tags


def _learned(member, method, X, y, task, sequence):
    """``member.method(...)`` in a worker: the member comes back fitted."""
    return getattr(member, method)(X, y, task=task, sequence=sequence)
