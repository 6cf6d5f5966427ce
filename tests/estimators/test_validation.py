"""Bad input gets a clear ValueError, and a failed call leaves the estimator as it was."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.utils._param_validation import InvalidParameterError

from skprospective.estimators._validation import check_sequence, runs, split_sizes, task_array
from tests.helpers import incremental, prospective


@pytest.fixture(scope="module")
def fitted(gait):
    X, y, task, sequence = gait
    est = incremental()
    mask = task == task[0]
    return est.partial_fit(X[mask], y[mask], task=task[0], sequence=sequence[mask])


def _snapshot(est, X):
    return list(est.tasks_), est.predict(X, task=est.tasks_[0]), len(est.history_)


def _assert_unchanged(est, X, snapshot):
    tasks, pred, n_runs = snapshot
    assert est.tasks_ == tasks
    assert len(est.history_) == n_runs
    np.testing.assert_array_equal(est.predict(X, task=tasks[0]), pred)


@pytest.mark.parametrize(
    "corrupt, match",
    [
        (lambda X, y: (np.where(np.arange(X.size).reshape(X.shape) == 7, np.nan, X), y), "NaN"),
        (lambda X, y: (np.where(np.arange(X.size).reshape(X.shape) == 7, np.inf, X), y),
         "infinity"),
        (lambda X, y: (X, np.where(np.arange(y.size) == 3, np.nan, y)), "NaN"),
        (lambda X, y: (X[:, :-1], y), "features"),
        (lambda X, y: (X, y[:-5]), "inconsistent numbers of samples"),
        (lambda X, y: (X[:6], y[:6]), "shorter than needed"),
        (lambda X, y: (X[0], y[:1]), "2D array"),
    ],
    ids=["nan-X", "inf-X", "nan-y", "n-features", "length-mismatch", "too-short", "1d-X"],
)
def test_bad_partial_fit_input_is_refused_and_changes_nothing(fitted, gait, corrupt, match):
    X, y = gait[0][:120], gait[1][:120]
    snapshot = _snapshot(fitted, X)
    bad_X, bad_y = corrupt(X.copy(), y.copy())
    with pytest.raises(ValueError, match=match):
        fitted.partial_fit(bad_X, bad_y, task="new-task")
    _assert_unchanged(fitted, X, snapshot)


def test_fresh_estimator_stays_unfitted_after_a_failed_fit(gait):
    X, y = gait[0][:100], gait[1][:100]
    est = prospective()
    X = X.copy()
    X[3, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        est.fit(X, y)
    assert not hasattr(est, "module_") and not hasattr(est, "tasks_")


def test_unknown_task_at_predict(fitted, gait):
    with pytest.raises(ValueError, match="Unknown task"):
        fitted.predict(gait[0][:10], task="stairs")


def test_task_array_must_match_X(fitted, gait):
    with pytest.raises(ValueError, match="task must be a single label or have shape"):
        fitted.predict(gait[0][:10], task=[fitted.tasks_[0]] * 3)
    with pytest.raises(ValueError, match="sequence must have shape"):
        fitted.predict(gait[0][:10], sequence=[0, 1])


def test_wrong_number_of_features_at_predict(fitted, gait):
    with pytest.raises(ValueError, match="features"):
        fitted.predict(gait[0][:10, :-1])
    with pytest.raises(ValueError, match="NaN"):
        fitted.predict(np.full((4, gait[0].shape[1]), np.nan))


def test_task_required_when_several_were_learned(gait):
    X, y, task, sequence = gait
    est = incremental().fit(X, y, task=task)
    with pytest.raises(ValueError, match="pass task="):
        est.predict(X[:5])


@pytest.mark.parametrize("params, name", [
    ({"strategy": "magic"}, "strategy"),
    ({"window": 0}, "window"),
    ({"head": "many"}, "head"),
    ({"validation_fraction": 1.0}, "validation_fraction"),
    ({"optimizer": "lbfgs"}, "optimizer"),
])
def test_invalid_parameters_are_named(gait, params, name):
    X, y = gait[0][:100], gait[1][:100]
    est = incremental(**params)  # stored as given; checked when fitting
    with pytest.raises(InvalidParameterError, match=f"The '{name}' parameter of "
                                                    "TaskIncrementalRegressor must be"):
        est.fit(X, y)
    assert not hasattr(est, "module_")


def test_task_and_sequence_arrays():
    np.testing.assert_array_equal(task_array(None, 3), [0, 0, 0])
    np.testing.assert_array_equal(task_array("walk", 2), ["walk", "walk"])
    with pytest.raises(ValueError, match="task must be a single label or have shape"):
        task_array(["a", "b"], 3)
    np.testing.assert_array_equal(check_sequence([1, 1, 2], 3), [1, 1, 2])
    with pytest.raises(ValueError, match="sequence must have shape"):
        check_sequence([0, 1], 3)


@settings(max_examples=80, deadline=None)
@given(n=st.integers(1, 400), fraction=st.floats(0.01, 0.99), window=st.integers(1, 40))
def test_split_sizes_are_time_ordered_parts_with_a_full_training_window(n, fraction, window):
    try:
        n_train, n_valid = split_sizes(n, fraction, window, "walk")
    except ValueError as error:
        assert "shorter than needed" in str(error) and "'walk'" in str(error)
        assert n - max(1, int(round(n * fraction))) < max(2, window)
        return
    assert n_train + n_valid == n
    assert n_valid == max(1, int(round(n * fraction)))
    assert n_train >= max(2, window)


@settings(max_examples=50, deadline=None)
@given(tasks=st.lists(st.sampled_from("ab"), min_size=1, max_size=40),
       trials=st.lists(st.integers(0, 2), min_size=40, max_size=40))
def test_runs_change_exactly_where_the_task_or_the_trial_changes(tasks, trials):
    tasks = np.asarray(tasks, dtype=object)
    sequence = np.asarray(trials[: len(tasks)])
    ids = runs(tasks, sequence)
    assert ids[0] == 1 and (np.diff(ids) >= 0).all()
    changed = np.r_[False, (tasks[1:] != tasks[:-1]) | (sequence[1:] != sequence[:-1])]
    np.testing.assert_array_equal(np.r_[False, np.diff(ids) == 1], changed)
    np.testing.assert_array_equal(runs(tasks, None), np.cumsum(np.r_[True, tasks[1:] != tasks[:-1]]))
