"""PerTaskRegressor: one classic model per task, on the deep estimators' windows."""

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.ensemble import RandomForestRegressor
from sklearn.linear_model import LinearRegression, Ridge

from skprospective.estimators import PerTaskRegressor
from skprospective.preprocessing import causal_windows
from tests.helpers import make_gait


def test_each_task_gets_its_own_model_on_causal_windows():
    X, y, task, sequence = make_gait()
    est = PerTaskRegressor(LinearRegression(), window=5).fit(X, y, task=task, sequence=sequence)
    assert est.tasks_ == list(dict.fromkeys(task))
    for label in est.tasks_:
        rows = task == label
        windows = causal_windows(X[rows], 5, sequence[rows]).reshape(rows.sum(), -1)
        expected = LinearRegression().fit(windows, y[rows]).predict(windows)
        np.testing.assert_allclose(est.predict(X[rows], task=label, sequence=sequence[rows]),
                                   expected)


def test_partial_fit_adds_tasks_and_leaves_the_others_alone():
    X, y, task, sequence = make_gait()
    labels = list(dict.fromkeys(task))
    est = PerTaskRegressor(Ridge(), window=4)
    est.partial_fit(X[task == labels[0]], y[task == labels[0]], task=labels[0])
    first = est.estimators_[labels[0]]
    est.partial_fit(X[task == labels[1]], y[task == labels[1]], task=labels[1])
    assert est.tasks_ == labels[:2] and est.estimators_[labels[0]] is first
    with pytest.raises(ValueError, match="Unknown task"):
        est.predict(X[:10], task=labels[2])
    with pytest.raises(ValueError, match="pass task="):
        est.predict(X[:10])


def test_random_state_of_the_inner_model_is_reachable_for_seeding():
    X, y, task, sequence = make_gait()
    est = PerTaskRegressor(RandomForestRegressor(n_estimators=3), window=3)
    assert "estimator__random_state" in est.get_params(deep=True)
    a = clone(est).set_params(estimator__random_state=0).fit(X, y, task=task)
    b = clone(est).set_params(estimator__random_state=0).fit(X, y, task=task)
    np.testing.assert_array_equal(a.predict(X, task=task), b.predict(X, task=task))


def test_bad_input_is_refused():
    X, y, task, sequence = make_gait()
    with pytest.raises(ValueError, match="NaN"):
        PerTaskRegressor(Ridge()).fit(np.where(X > 1e9, X, np.nan), y)
    with pytest.raises(ValueError, match="inconsistent numbers of samples"):
        PerTaskRegressor(Ridge()).fit(X, y[:-1])
    fitted = PerTaskRegressor(Ridge(), window=2).fit(X, y)
    with pytest.raises(ValueError, match="features"):
        fitted.predict(X[:, :2])
