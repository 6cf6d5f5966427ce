"""task/sequence through scikit-learn metadata routing: GridSearchCV and cross_validate."""

import numpy as np
import pytest
import sklearn
from sklearn.model_selection import GridSearchCV, KFold, cross_validate

from skprospective import TaskIncrementalRegressor
from skprospective.metrics import neg_rmse_scorer, r2_scorer


@pytest.fixture
def interleaved(gait):
    """Trials of all tasks interleaved, so every contiguous fold holds every task."""
    X, y, task, sequence = gait
    blocks, rank = [], {}
    for trial in dict.fromkeys(sequence):
        rows = np.flatnonzero(sequence == trial)
        rank[trial] = sum(task[b[0]] == task[rows[0]] for b in blocks)
        blocks.append(rows)
    # Trial-major order: first trial of every task, then the second of every task.
    order = np.concatenate(sorted(blocks, key=lambda b: (rank[sequence[b[0]]], str(task[b[0]]))))
    return X[order], y[order], task[order], sequence[order]


@pytest.fixture
def routing():
    with sklearn.config_context(enable_metadata_routing=True):
        yield


def _estimator():
    return (
        TaskIncrementalRegressor(window=6, max_epochs=2, batch_size=64, random_state=0)
        .set_fit_request(task=True, sequence=True)
        .set_score_request(task=True, sequence=True)
        .set_predict_request(task=True, sequence=True)
    )


def test_grid_search_routes_task_and_sequence(routing, interleaved):
    X, y, task, sequence = interleaved
    search = GridSearchCV(_estimator(), {"window": [4, 8]}, cv=KFold(2))
    search.fit(X, y, task=task, sequence=sequence)
    assert set(search.best_estimator_.tasks_) == set(task)
    assert np.isfinite(search.cv_results_["mean_test_score"]).all()
    assert search.score(X, y, task=task, sequence=sequence) == pytest.approx(
        search.best_estimator_.score(X, y, task=task, sequence=sequence)
    )


def test_cross_validate_routes_task_to_fit_and_scorer(routing, interleaved):
    X, y, task, sequence = interleaved
    est = _estimator()
    result = cross_validate(est, X, y, cv=KFold(2), scoring={"r2": r2_scorer, "rmse": neg_rmse_scorer},
                            params={"task": task, "sequence": sequence})
    assert len(result["test_r2"]) == 2 and np.isfinite(result["test_r2"]).all()
    assert (result["test_rmse"] < 0).all()
    # The scorer's R² is the estimator's own score on the same fold.
    default = cross_validate(est, X, y, cv=KFold(2), params={"task": task, "sequence": sequence})
    np.testing.assert_allclose(result["test_r2"], default["test_score"])


def test_without_a_request_routing_refuses_task(routing, interleaved):
    X, y, task, sequence = interleaved
    est = TaskIncrementalRegressor(window=6, max_epochs=1)
    with pytest.raises(Exception, match="task"):
        GridSearchCV(est, {"window": [4]}, cv=KFold(2)).fit(X, y, task=task)


def test_a_scorer_without_the_task_says_how_to_route_it(gait):
    X, y, task, sequence = gait
    est = TaskIncrementalRegressor(window=6, max_epochs=1, random_state=0)
    est.fit(X, y, task=task, sequence=sequence)
    with pytest.raises(ValueError, match="enable_metadata_routing"):
        r2_scorer(est, X, y)
    assert np.isfinite(r2_scorer(est, X, y, task=task, sequence=sequence))
