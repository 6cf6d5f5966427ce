"""task_incremental, split_task and task_holdout_split: stage scores over all predictions,
unsplit tasks, the summary table, bad input, classic baselines, and time-ordered hold-outs."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.base import clone
from sklearn.ensemble import RandomForestRegressor
from sklearn.linear_model import LinearRegression
from sklearn.metrics import r2_score
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVR

from skprospective.datasets import make_gait_tasks
from skprospective.evaluation import split_task, task_holdout_split, task_incremental
from skprospective.metrics import backward_transfer, forgetting_ratio
from skprospective.preprocessing import CausalWindows
from skprospective.strategies import EWC, PNN
from tests.helpers import incremental, task_parts


@pytest.fixture(scope="module")
def unsplit():
    """label -> (X, y, sequence) of three synthetic gait tasks."""
    bunch = make_gait_tasks(n_tasks=3, n_samples=200, random_state=1)
    X, y = bunch.data.to_numpy(), np.asarray(bunch.target, dtype=float).ravel()
    task, seq = np.asarray(bunch.task), np.asarray(bunch.sequence)
    return {label: (X[task == label], y[task == label], seq[task == label])
            for label in dict.fromkeys(task)}


def test_unsplit_tasks_are_split_in_time_order_like_split_task(unsplit):
    est = incremental()
    result = task_incremental(est, unsplit, test_size=0.25)
    explicit = task_incremental(
        est, {k: split_task(*v, test_size=0.25) for k, v in unsplit.items()})
    for metric in ("r2", "rmse", "nrmse"):
        np.testing.assert_array_equal(result.matrices[metric], explicit.matrices[metric])
    X, y, s = next(iter(unsplit.values()))
    X_tr, y_tr, X_te, y_te, s_tr, s_te = split_task(X, y, s, test_size=0.25)
    assert len(y_te) == round(0.25 * len(y))
    np.testing.assert_array_equal(np.r_[y_tr, y_te], y)  # nothing shuffled or lost


def test_summary_and_frame_carry_scores_transfer_and_timings(unsplit):
    result = task_incremental(incremental(), unsplit)
    summary = result.summary()
    labels = list(unsplit)
    assert list(summary.index) == labels
    np.testing.assert_array_equal(summary["r2"], result.matrices["r2"][-1])
    np.testing.assert_array_equal(summary["forgetting_ratio"][:-1], result.forgetting)
    np.testing.assert_array_equal(summary["backward_transfer"][1:], result.bwt)
    assert np.isnan(summary["forgetting_ratio"].iloc[-1])
    assert np.isnan(summary["backward_transfer"].iloc[0])
    assert (summary["fit_seconds"] > 0).all()
    frame = result.to_frame()
    assert len(frame) == 3 * len(labels) ** 2
    stage_times = frame.groupby("stage")["fit_seconds"].first().to_numpy()
    np.testing.assert_array_equal(stage_times, result.fit_seconds)


def test_transfer_from_the_normalised_error_matrix(unsplit):
    result = task_incremental(incremental(), unsplit)
    np.testing.assert_array_equal(result.backward_transfer("nrmse"),
                                  backward_transfer(result.matrices["nrmse"]))
    np.testing.assert_array_equal(result.forgetting_ratio("nrmse"),
                                  forgetting_ratio(result.matrices["nrmse"]))
    np.testing.assert_array_equal(result.backward_transfer(), result.bwt)
    # NRMSE divides each task's RMSE by that task's range: BWT changes, FR does not.
    assert not np.allclose(result.backward_transfer("nrmse"), result.bwt)
    np.testing.assert_allclose(result.forgetting_ratio("nrmse"), result.forgetting)
    with pytest.raises(ValueError, match="error matrix"):
        result.backward_transfer("r2")


@pytest.mark.parametrize("value, message", [
    ((np.zeros((10, 2)),), "got 1 items"),
    ((np.zeros((10, 2)), np.zeros(9)), "X has 10 samples but y has 9"),
    ((np.zeros((10, 2)), np.zeros(10), np.zeros(3)), "sequence has 3 entries"),
    ((np.zeros((1, 2)), np.zeros(1)), "cannot be split"),
])
def test_bad_tasks_are_refused_clearly(value, message):
    with pytest.raises(ValueError, match=message):
        task_incremental(incremental(), {"a": value})


def test_bad_test_size_and_no_tasks_are_refused():
    with pytest.raises(ValueError, match="test_size"):
        split_task(np.zeros((10, 2)), np.zeros(10), test_size=1.0)
    with pytest.raises(ValueError, match="empty"):
        task_incremental(incremental(), {})


@pytest.mark.parametrize("regressor", [
    LinearRegression(),
    SVR(C=1.0),
    RandomForestRegressor(n_estimators=5, random_state=0),
], ids=["linear", "svr", "random_forest"])
def test_classic_baselines_are_refitted_on_every_task_seen_so_far(unsplit, regressor):
    pipe = make_pipeline(CausalWindows(window=4), StandardScaler(), regressor)
    tasks = {k: split_task(*v[:2]) for k, v in unsplit.items()}
    result = task_incremental(pipe, tasks)
    labels = list(tasks)
    for i in range(len(labels)):
        # Stage i by hand: a fresh fit on the training parts of tasks 0..i, concatenated.
        seen = [tasks[label] for label in labels[: i + 1]]
        by_hand = clone(pipe).fit(np.concatenate([t[0] for t in seen]),
                                  np.concatenate([t[1] for t in seen]))
        for j, label in enumerate(labels):
            _, _, X_te, y_te = tasks[label]
            rmse = np.sqrt(np.mean((by_hand.predict(X_te) - y_te) ** 2))
            assert result.matrices["rmse"][i, j] == pytest.approx(rmse, rel=1e-9)
    # The last stage is not a refit on the last task alone (that would forget).
    X_last, y_last, X0_te, y0_te = tasks[labels[-1]][0], tasks[labels[-1]][1], *tasks[labels[0]][2:]
    only_last = clone(pipe).fit(X_last, y_last)
    assert np.sqrt(np.mean((only_last.predict(X0_te) - y0_te) ** 2)) != pytest.approx(
        result.matrices["rmse"][-1, 0], rel=1e-6)


def _tasks(gait):
    tasks = {}
    for label, (X, y, s) in task_parts(gait).items():
        n = int(0.7 * len(X))
        tasks[label] = (X[:n], y[:n], X[n:], y[n:], s[:n], s[n:])
    return tasks


@pytest.mark.parametrize("strategy", [EWC(), PNN()], ids=["ewc", "pnn"])
def test_stage_scores_are_over_all_predictions_of_the_stage(gait, strategy):
    est = incremental(strategy=strategy)
    tasks = _tasks(gait)
    result = task_incremental(est, tasks)
    # Replay the protocol by hand: the same fits, scored with sklearn on all predictions.
    replay = clone(est)
    labels = list(tasks)
    for i, label in enumerate(labels):
        X, y, _, _, s, _ = tasks[label]
        replay.partial_fit(X, y, task=label, sequence=s)
        for j, other in enumerate(labels[: i + 1]):
            _, _, X_te, y_te, _, s_te = tasks[other]
            y_hat = replay.predict(X_te, task=other, sequence=s_te)
            assert result.matrices["r2"][i, j] == pytest.approx(r2_score(y_te, y_hat),
                                                                abs=1e-12)
            rmse = np.sqrt(np.mean((y_te - y_hat) ** 2))
            assert result.matrices["rmse"][i, j] == pytest.approx(rmse, rel=1e-10)
    # ... which is not the mean of per-batch scores.
    per_batch = np.mean([r2_score(y_te[k : k + 20], y_hat[k : k + 20])
                         for k in range(0, len(y_te) - 19, 20)])
    assert abs(per_batch - r2_score(y_te, y_hat)) > 1e-3
    np.testing.assert_allclose(result.bwt, backward_transfer(result.matrices["rmse"]))
    np.testing.assert_allclose(result.forgetting, forgetting_ratio(result.matrices["rmse"]))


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
