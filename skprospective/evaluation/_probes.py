"""Linear and MLP probes of frozen backbone features for locomotion-task classification.

Dey et al. (TMLR 2025, "Probing downstream performance") classify the locomotion task
from the shared backbone's features f_s(window) with linear and non-linear probes.
"""

from numbers import Integral

import numpy as np
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import PredefinedSplit, cross_validate
from sklearn.neural_network import MLPClassifier
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils.validation import check_array

__all__ = ["contiguous_folds", "probe"]


def contiguous_folds(labels, n_splits=5):
    """Fold id of each sample: ``n_splits`` contiguous time blocks within every class.

    Neighbouring samples of a time series (and their overlapping causal windows) are
    nearly identical, so shuffled K-fold would put near-duplicates on both sides of a
    split and inflate a probe's accuracy. Instead the samples of each class, in their
    given (time) order, are cut into ``n_splits`` contiguous blocks, and fold ``k`` tests
    on block ``k`` of every class: folds are stratified and leak only at the few block
    edges (at most one window length per edge).

    Parameters
    ----------
    labels : array-like of shape (n_samples,)
        Class of each time-ordered sample.
    n_splits : int, default=5

    Returns
    -------
    fold : ndarray of shape (n_samples,), dtype int
        Test fold of each sample, for :class:`~sklearn.model_selection.PredefinedSplit`.

    Examples
    --------
    >>> contiguous_folds(["a"] * 4 + ["b"] * 4, n_splits=2)
    array([0, 0, 1, 1, 0, 0, 1, 1])
    """
    labels = np.asarray(labels)
    fold = np.empty(labels.shape[0], dtype=int)
    for cls in np.unique(labels):
        idx = np.flatnonzero(labels == cls)
        if idx.size < n_splits:
            raise ValueError(
                f"class {cls!r} has {idx.size} samples, fewer than n_splits={n_splits}."
            )
        for k, block in enumerate(np.array_split(idx, n_splits)):
            fold[block] = k
    return fold


def _make_probe(kind, random_state):
    if kind == "linear":
        clf = LogisticRegression(max_iter=2000)
    elif kind == "mlp":
        clf = MLPClassifier(
            hidden_layer_sizes=(64,), max_iter=500, early_stopping=True,
            random_state=random_state,
        )
    else:
        raise ValueError(f"kind must be 'linear' or 'mlp', got {kind!r}.")
    return make_pipeline(StandardScaler(), clf)


def probe(
    estimator,
    X,
    task_labels,
    kind="linear",
    cv=5,
    *,
    task=None,
    sequence=None,
    random_state=None,
):
    """Cross-validated accuracy of a probe that classifies the task from frozen features.

    The features are ``estimator.transform(X, task=task, sequence=sequence)`` (the
    deep estimators return backbone features of shape ``(n_samples, n_hidden)``; any
    transformer works). The estimator is not refitted. The probe is
    ``StandardScaler`` + ``LogisticRegression`` (``kind="linear"``) or
    ``StandardScaler`` + ``MLPClassifier`` with one hidden layer of 64 units and early
    stopping (``kind="mlp"``), scored with :func:`~sklearn.model_selection.cross_validate`.

    Parameters
    ----------
    estimator : fitted estimator with ``transform``
    X : array-like of shape (n_samples, n_features)
        Time-ordered inputs.
    task_labels : array-like of shape (n_samples,)
        Locomotion task of each sample (the probe's target).
    kind : {"linear", "mlp"}, default="linear"
    cv : int or cross-validation splitter, default=5
        An int ``k`` uses :func:`contiguous_folds` (``k`` contiguous time blocks per
        task, to avoid temporal leakage); a splitter or iterable is used as given.
    task, sequence : default=None
        Passed to ``estimator.transform`` when given.
    random_state : int or None, default=None
        Seed of the MLP probe.

    Returns
    -------
    result : dict
        ``accuracy``, ``accuracy_std``, ``balanced_accuracy``, ``balanced_accuracy_std``
        (mean and std over folds), ``chance_accuracy`` (share of the most frequent
        task), ``chance_balanced_accuracy`` (1 / number of tasks), ``n_features``.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.preprocessing import FunctionTransformer
    >>> rng = np.random.RandomState(0)
    >>> labels = np.repeat([0, 1, 2], 100)
    >>> X = rng.normal(size=(300, 4)) + labels[:, None]
    >>> result = probe(FunctionTransformer().fit(X), X, labels, kind="linear")
    >>> bool(result["balanced_accuracy"] > 0.8 > result["chance_balanced_accuracy"])
    True
    """
    kwargs = {k: v for k, v in (("task", task), ("sequence", sequence)) if v is not None}
    features = check_array(estimator.transform(X, **kwargs), dtype=np.float64)
    labels = np.asarray(task_labels)
    if labels.shape != (features.shape[0],):
        raise ValueError(
            f"task_labels must have shape ({features.shape[0]},), got {labels.shape}."
        )
    classes, counts = np.unique(labels, return_counts=True)
    if classes.size < 2:
        raise ValueError("a probe needs at least two tasks in task_labels.")
    splitter = PredefinedSplit(contiguous_folds(labels, cv)) if isinstance(cv, Integral) else cv
    scores = cross_validate(
        _make_probe(kind, random_state), features, labels, cv=splitter,
        scoring=("accuracy", "balanced_accuracy"),
    )
    return {
        "accuracy": float(np.mean(scores["test_accuracy"])),
        "accuracy_std": float(np.std(scores["test_accuracy"])),
        "balanced_accuracy": float(np.mean(scores["test_balanced_accuracy"])),
        "balanced_accuracy_std": float(np.std(scores["test_balanced_accuracy"])),
        "chance_accuracy": float(counts.max() / counts.sum()),
        "chance_balanced_accuracy": 1.0 / classes.size,
        "n_features": int(features.shape[1]),
    }
