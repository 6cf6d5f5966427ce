"""fit_mode="sequential": fit learns the tasks in order, so searches tune continual behaviour."""

import warnings

import numpy as np
import pytest
import sklearn
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.model_selection import GridSearchCV
from sklearn.utils._param_validation import InvalidParameterError
from skorch.callbacks import Callback
from strategy_helpers import FAST, learn

from skprospective import ProspectiveRehearsalRegressor, TaskIncrementalRegressor
from skprospective.evaluation import task_holdout_split


@pytest.mark.parametrize("strategy", ["ewc", "gem", "prospective"])
def test_sequential_fit_is_partial_fit_task_by_task(gait3, strategy):
    X, y, task, sequence = gait3
    fitted = TaskIncrementalRegressor(strategy=strategy, fit_mode="sequential", **FAST)
    fitted.fit(X, y, task=task, sequence=sequence)
    stepped = learn(TaskIncrementalRegressor(strategy=strategy, **FAST), gait3)
    assert fitted.tasks_ == stepped.tasks_ == list(dict.fromkeys(task))
    for label in fitted.tasks_:
        rows = task == label
        np.testing.assert_array_equal(
            fitted.predict(X[rows], task=label, sequence=sequence[rows]),
            stepped.predict(X[rows], task=label, sequence=sequence[rows]),
        )


def test_sequential_fit_starts_from_scratch(gait3):
    X, y, task, sequence = gait3
    est = TaskIncrementalRegressor(strategy="replay", fit_mode="sequential", **FAST)
    first = est.fit(X, y, task=task, sequence=sequence).predict(X, task=task, sequence=sequence)
    again = est.fit(X, y, task=task, sequence=sequence).predict(X, task=task, sequence=sequence)
    np.testing.assert_array_equal(first, again)
    assert len(est.tasks_) == 3


def _search_scores(gait3, fit_mode):
    X, y, task, sequence = gait3
    grid = {"strategy_params": [{"ewc_lambda": 0.0}, {"ewc_lambda": 1e4}]}
    with sklearn.config_context(enable_metadata_routing=True):
        est = (TaskIncrementalRegressor(strategy="ewc", fit_mode=fit_mode, **FAST)
               .set_fit_request(task=True, sequence=True)
               .set_score_request(task=True, sequence=True))
        search = GridSearchCV(est, grid, cv=task_holdout_split(task)).fit(
            X, y, task=task, sequence=sequence)
    return search.cv_results_["mean_test_score"]


def test_a_search_over_the_penalty_weight_needs_sequential_fit(gait3):
    sequential = _search_scores(gait3, "sequential")
    assert np.isfinite(sequential).all()
    assert abs(sequential[0] - sequential[1]) > 1e-4  # the penalty acts on later tasks
    # Learnt jointly there is no earlier task to protect: λ changes nothing at all.
    joint = _search_scores(gait3, "joint")
    assert joint[0] == joint[1]


class FailOnSecondTask(Callback):
    def __init__(self):
        self.runs = []

    def on_train_begin(self, net, **kwargs):
        self.runs.append(1)
        if len(self.runs) == 2:
            raise RuntimeError("stopped while learning the second task")


def test_a_failed_sequential_fit_leaves_the_previous_model(gait3):
    X, y, task, sequence = gait3
    est = TaskIncrementalRegressor(strategy="ewc", fit_mode="sequential", **FAST)
    est.fit(X[task == task[0]], y[task == task[0]], task=task[task == task[0]])
    before = est.predict(X, task=task[0])
    est.set_params(callbacks=[FailOnSecondTask()])
    with pytest.raises(RuntimeError, match="second task"):
        est.fit(X, y, task=task, sequence=sequence)
    assert est.tasks_ == [task[0]]
    np.testing.assert_array_equal(est.predict(X, task=task[0]), before)


def test_unknown_fit_mode_is_rejected(gait3):
    X, y, task, _ = gait3
    with pytest.raises(InvalidParameterError, match="fit_mode"):
        TaskIncrementalRegressor(fit_mode="stepwise", **FAST).fit(X, y, task=task)
    assert ProspectiveRehearsalRegressor(fit_mode="sequential").get_params()["fit_mode"] == (
        "sequential")


@settings(max_examples=60, deadline=None)
@given(sizes=st.lists(st.integers(2, 40), min_size=1, max_size=5),
       test_size=st.floats(0.05, 0.95), seed=st.integers(0, 2**16))
def test_holdout_split_keeps_every_task_in_time_order(sizes, test_size, seed):
    labels = np.repeat(np.arange(len(sizes)), sizes)
    task = np.random.default_rng(seed).permutation(labels)  # tasks interleaved
    try:
        [(train, test)] = task_holdout_split(task, test_size=test_size)
    except ValueError as error:  # only when some task is too short for this test_size
        assert "cannot be split" in str(error)
        assert any(round((1 - test_size) * n) in (0, n) for n in sizes)
        return
    assert np.array_equal(np.sort(np.concatenate([train, test])), np.arange(len(task)))
    assert not set(train) & set(test)
    for label, n in enumerate(sizes):
        rows_train, rows_test = train[task[train] == label], test[task[test] == label]
        assert len(rows_train) == round((1 - test_size) * n)
        assert rows_train.max() < rows_test.min()  # the held-out part is the task's last


@pytest.mark.parametrize("task, test_size, message", [
    (["a", "a", "b"], 0.5, "Task 'b' has 1 samples"),
    (["a"] * 4, 1.0, "test_size"),
    (np.zeros((2, 2)), 0.2, "1-D"),
    ([], 0.2, "non-empty"),
])
def test_holdout_split_errors(task, test_size, message):
    with pytest.raises(ValueError, match=message):
        task_holdout_split(task, test_size=test_size)


def test_a_rehearsal_budget_below_the_number_of_tasks_warns(gait3):
    est = TaskIncrementalRegressor(strategy="replay", rehearsal_size=2, **FAST)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        learn(est, gait3, n_tasks=2)  # 2 // 2 = 1 sample each: no warning yet
    assert all(len(v) for v in est.rehearsal_samples_.values())
    with pytest.warns(UserWarning, match="rehearsal_size=2 is smaller than the number"):
        learn(est, gait3, start=2)
    assert est.buffer_.quota() == 0
