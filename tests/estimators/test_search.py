"""Searches: task/sequence through metadata routing (GridSearchCV, cross_validate), and
tuning a strategy's parameters or the strategy itself with fit_mode="sequential"."""

import numpy as np
import pytest
import sklearn
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV, KFold, cross_validate

from skprospective.evaluation import task_holdout_split
from skprospective.metrics import neg_rmse_scorer, r2_scorer
from skprospective.strategies import EWC, Prospective, Replay
from tests.helpers import fast_strategy, incremental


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
        incremental()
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
    est = incremental(max_epochs=1)
    with pytest.raises(Exception, match="task"):
        GridSearchCV(est, {"window": [4]}, cv=KFold(2)).fit(X, y, task=task)


def test_a_scorer_without_the_task_says_how_to_route_it(gait):
    X, y, task, sequence = gait
    est = incremental(max_epochs=1)
    est.fit(X, y, task=task, sequence=sequence)
    with pytest.raises(ValueError, match="enable_metadata_routing"):
        r2_scorer(est, X, y)
    assert np.isfinite(r2_scorer(est, X, y, task=task, sequence=sequence))


def _search(gait, estimator, grid):
    """GridSearchCV over ``grid`` with a time-ordered hold-out of every task, routed."""
    X, y, task, sequence = gait
    with sklearn.config_context(enable_metadata_routing=True):
        est = estimator.set_fit_request(task=True, sequence=True)
        search = GridSearchCV(est, grid, cv=task_holdout_split(task), scoring=r2_scorer)
        return search.fit(X, y, task=task, sequence=sequence)


def test_a_search_over_the_penalty_weight_of_a_strategy_object(gait):
    lambdas = [1, 10, 100]
    strategy = EWC()
    search = _search(gait, incremental(strategy=strategy, fit_mode="sequential"),
                     {"strategy__ewc_lambda": lambdas})
    results = search.cv_results_
    assert len(results["params"]) == len(lambdas)
    assert [p["strategy__ewc_lambda"] for p in results["params"]] == lambdas
    scores = results["mean_test_score"]
    assert np.isfinite(scores).all()
    assert len(set(scores.tolist())) == len(lambdas)  # λ acts on the later tasks
    best = search.best_estimator_
    assert type(best.strategy_) is EWC
    assert best.strategy_.ewc_lambda == search.best_params_["strategy__ewc_lambda"]
    assert best.strategy_.ewc_lambda == lambdas[int(np.argmax(scores))]
    assert strategy.ewc_lambda == 2.0  # the configured object was cloned, never changed
    assert not hasattr(strategy, "fisher_")


def test_a_search_over_the_penalty_weight_needs_sequential_fit(gait):
    def scores(fit_mode):
        search = _search(gait, incremental(strategy=EWC(), fit_mode=fit_mode),
                         {"strategy__ewc_lambda": [0.0, 1e4]})
        return search.cv_results_["mean_test_score"]

    sequential = scores("sequential")
    assert np.isfinite(sequential).all()
    assert abs(sequential[0] - sequential[1]) > 1e-4  # the penalty acts on later tasks
    # Learnt jointly there is no earlier task to protect: λ changes nothing at all.
    joint = scores("joint")
    assert joint[0] == joint[1]


def test_a_search_over_strategies(gait):
    candidates = [Replay(), fast_strategy(Prospective, horizon=3), EWC()]
    search = _search(gait, incremental(fit_mode="sequential"), {"strategy": candidates})
    results = search.cv_results_
    assert len(results["params"]) == len(candidates)
    assert [type(p["strategy"]) for p in results["params"]] == [Replay, Prospective, EWC]
    assert np.isfinite(results["mean_test_score"]).all()
    chosen = search.best_params_["strategy"]
    best = search.best_estimator_
    assert type(best.strategy_) is type(chosen)
    assert best.strategy_.get_params() == chosen.get_params()
    assert best.strategy_ is not chosen and not hasattr(chosen, "dynamics_")
    assert chosen is candidates[int(np.argmax(results["mean_test_score"]))]
    # Each candidate was really used: the searched model equals a direct fit of it.
    X, y, task, sequence = gait
    (train, test), = task_holdout_split(task)
    index = [type(c) for c in candidates].index(type(chosen))
    direct = clone(incremental(strategy=candidates[index], fit_mode="sequential")).fit(
        X[train], y[train], task=task[train], sequence=sequence[train])
    score = direct.score(X[test], y[test], task=task[test], sequence=sequence[test])
    assert results["mean_test_score"][index] == pytest.approx(score, abs=1e-12)
