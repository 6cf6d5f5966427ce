"""SeedEnsembleRegressor: the mean of members that differ only in their seed."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from sklearn.base import clone
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import InvalidParameterError

from skprospective import SeedEnsembleRegressor, load_model, save_model
from skprospective.datasets import make_gait_tasks
from skprospective.deploy import StreamingPredictor, export_model
from tests.helpers import incremental, prospective


@pytest.fixture(scope="module")
def three_tasks():
    """Three clearly different synthetic gait tasks (synthetic)."""
    bunch = make_gait_tasks(n_tasks=3, n_samples=300, shift=2.0, random_state=1)
    return (bunch.data.to_numpy(), np.asarray(bunch.target, dtype=float).ravel(),
            np.asarray(bunch.task), np.asarray(bunch.sequence))


def learn_in_order(est, data):
    X, y, task, sequence = data
    for label in dict.fromkeys(task):
        rows = task == label
        est.partial_fit(X[rows], y[rows], task=label, sequence=sequence[rows])
    return est


@pytest.fixture(scope="module")
def fitted(three_tasks):
    member = incremental(strategy="replay", recognizer_epochs=30)
    return learn_in_order(SeedEnsembleRegressor(member, n_members=3, random_state=7),
                          three_tasks)


def member_seeds(random_state, n):
    rng = check_random_state(random_state)
    return [int(rng.randint(np.iinfo(np.int32).max)) for _ in range(n)]


def test_prediction_is_the_members_mean(fitted, three_tasks):
    X, _, task, sequence = three_tasks
    members = [m.predict(X, task=task, sequence=sequence) for m in fitted.members_]
    np.testing.assert_allclose(fitted.predict(X, task=task, sequence=sequence),
                               np.mean(members, axis=0))
    # The members differ (else averaging would buy nothing).
    assert np.abs(members[0] - members[1]).max() > 1e-3
    assert fitted.tasks_ == fitted.members_[0].tasks_ == list(dict.fromkeys(task))
    assert fitted.n_features_in_ == X.shape[1]


def test_each_member_is_the_estimator_at_its_own_seed(fitted, three_tasks):
    X, _, task, sequence = three_tasks
    seeds = member_seeds(7, 3)
    assert [m.random_state for m in fitted.members_] == seeds
    alone = learn_in_order(clone(fitted.estimator).set_params(random_state=seeds[1],
                                                             recognizer=None), three_tasks)
    np.testing.assert_array_equal(alone.predict(X, task=task, sequence=sequence),
                                  fitted.members_[1].predict(X, task=task, sequence=sequence))


def test_fewer_members_are_the_first_of_more(three_tasks):
    X, y, task, sequence = three_tasks
    rows = task == task[0]
    two = SeedEnsembleRegressor(incremental(), n_members=2, random_state=3).fit(
        X[rows], y[rows], sequence=sequence[rows])
    three = SeedEnsembleRegressor(incremental(), n_members=3, random_state=3).fit(
        X[rows], y[rows], sequence=sequence[rows])
    assert ([m.random_state for m in two.members_]
            == [m.random_state for m in three.members_[:2]])


def test_same_random_state_same_predictions(three_tasks, fitted):
    X, _, task, sequence = three_tasks
    again = learn_in_order(clone(fitted), three_tasks)
    np.testing.assert_array_equal(again.predict(X, task=task, sequence=sequence),
                                  fitted.predict(X, task=task, sequence=sequence))


def test_only_the_first_member_learns_a_recogniser(fitted, three_tasks):
    X, _, _, sequence = three_tasks
    assert fitted.members_[0].recognizer_ is not None
    assert all(m.recognizer_ is None for m in fitted.members_[1:])
    np.testing.assert_array_equal(fitted.predict_task_proba(X, sequence=sequence),
                                  fitted.members_[0].predict_task_proba(X, sequence=sequence))


def test_auto_routes_every_member_by_the_recognised_task(fitted, three_tasks):
    X, _, task, sequence = three_tasks
    recognised = fitted.predict_task(X, sequence=sequence)
    assert np.mean(recognised == task) > 0.9
    np.testing.assert_allclose(fitted.predict(X, task="auto", sequence=sequence),
                               fitted.predict(X, task=recognised, sequence=sequence))


def test_soft_blends_the_members_mean_of_each_task(fitted, three_tasks):
    X, _, _, sequence = three_tasks
    proba = fitted.predict_task_proba(X, sequence=sequence)
    blend = sum(proba[:, k] * fitted.predict(X, task=label, sequence=sequence)
                for k, label in enumerate(fitted.tasks_))
    np.testing.assert_allclose(fitted.predict(X, task="soft", sequence=sequence), blend)


def test_score_and_input_gradient_are_the_ensembles(fitted, three_tasks):
    X, y, task, sequence = three_tasks
    pred = fitted.predict(X, task=task, sequence=sequence)
    r2 = 1 - np.sum((y - pred) ** 2) / np.sum((y - y.mean()) ** 2)
    assert fitted.score(X, y, task=task, sequence=sequence) == pytest.approx(r2)
    grads = [m.input_gradient(X[:80], y[:80], task=task[:80]) for m in fitted.members_]
    np.testing.assert_allclose(fitted.input_gradient(X[:80], y[:80], task=task[:80]),
                               np.mean(grads, axis=0))


def test_a_failed_partial_fit_leaves_every_member_as_it_was(fitted, three_tasks):
    X, y, task, sequence = three_tasks
    before = fitted.predict(X, task=task, sequence=sequence)
    bad = X[:100].copy()
    bad[5, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        fitted.partial_fit(bad, y[:100], task="new")
    with pytest.raises(ValueError, match="Unknown task"):
        fitted.predict(X, task="new")
    assert fitted.tasks_ == fitted.members_[0].tasks_ and "new" not in fitted.tasks_
    np.testing.assert_array_equal(fitted.predict(X, task=task, sequence=sequence), before)


class _FailsAtOneSeed(type(incremental())):
    """A real estimator that cannot learn task "late" at one seed (the last member's)."""

    def partial_fit(self, X, y, task=None, sequence=None):
        if task == "late" and self.random_state == member_seeds(11, 2)[1]:
            raise RuntimeError("this member cannot learn it")
        return super().partial_fit(X, y, task=task, sequence=sequence)


def test_a_member_failing_after_others_learned_changes_nothing(three_tasks):
    X, y, task, sequence = three_tasks
    rows = task == task[0]
    ens = SeedEnsembleRegressor(_FailsAtOneSeed(**incremental().get_params()), n_members=2,
                                random_state=11).partial_fit(X[rows], y[rows], task="early")
    before = ens.predict(X, task="early")
    with pytest.raises(RuntimeError, match="cannot learn"):
        ens.partial_fit(X[~rows], y[~rows], task="late")
    assert ens.tasks_ == ["early"] and [m.tasks_ for m in ens.members_] == [["early"]] * 2
    np.testing.assert_array_equal(ens.predict(X, task="early"), before)


def test_prospective_members(three_tasks):
    X, y, task, sequence = three_tasks
    ens = learn_in_order(SeedEnsembleRegressor(prospective(), n_members=2, random_state=0),
                         three_tasks)
    assert [type(m).__name__ for m in ens.members_] == ["ProspectiveRehearsalRegressor"] * 2
    assert np.isfinite(ens.predict(X, task=task, sequence=sequence)).all()


def test_bad_parameters_and_unfitted_use_are_clear_errors(three_tasks):
    X, y, _, _ = three_tasks
    with pytest.raises(InvalidParameterError, match="n_members"):
        SeedEnsembleRegressor(incremental(), n_members=0).fit(X, y)
    with pytest.raises(InvalidParameterError, match="estimator"):
        SeedEnsembleRegressor(estimator="replay").fit(X, y)
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError):
        SeedEnsembleRegressor().predict(X)


def test_auto_without_recogniser_is_the_members_error(three_tasks):
    X, y, task, sequence = three_tasks
    ens = learn_in_order(SeedEnsembleRegressor(incremental(recognizer=None), n_members=2,
                                               random_state=0), three_tasks)
    with pytest.raises(ValueError, match="need a mode recogniser"):
        ens.predict(X, task="auto")


def test_save_and_load_keep_every_member(fitted, three_tasks, tmp_path):
    X, _, task, sequence = three_tasks
    path = tmp_path / "ensemble.pt"
    save_model(fitted, path)
    loaded = load_model(path)
    assert type(loaded) is SeedEnsembleRegressor
    assert loaded.get_params()["n_members"] == 3 and loaded.random_state == 7
    assert [m.random_state for m in loaded.members_] == [m.random_state
                                                         for m in fitted.members_]
    np.testing.assert_array_equal(loaded.predict(X, task=task, sequence=sequence),
                                  fitted.predict(X, task=task, sequence=sequence))
    np.testing.assert_array_equal(loaded.predict(X, task="soft", sequence=sequence),
                                  fitted.predict(X, task="soft", sequence=sequence))


@pytest.mark.parametrize("fmt", ["onnx", "pt2"])
def test_artifact_averages_the_members(fitted, three_tasks, tmp_path, fmt):
    X, _, task, sequence = three_tasks
    path = tmp_path / f"ensemble.{fmt}"
    meta = export_model(fitted, path, format=fmt, sampling_rate=100)
    assert meta["members"] == 3 and meta["recognizer"] == "summary"
    assert meta["estimator"] == "SeedEnsembleRegressor(TaskIncrementalRegressor)"
    label = fitted.tasks_[1]
    rows = sequence == sequence[task == label][0]
    stream = StreamingPredictor.from_artifact(path, task=label)
    online = np.array([stream.step(x) for x in X[rows]])
    np.testing.assert_allclose(online, fitted.predict(X[rows], task=label), atol=1e-4)
    # Task-free: the first member's probabilities, the members' mean of the chosen head.
    auto = StreamingPredictor.from_artifact(path, task="auto")
    commands = np.array([auto.step(x) for x in X[rows]])
    proba = fitted.predict_task_proba(X[rows])
    # The confidence is the last recognition's (every 30 ms by default).
    every = auto.switcher.period_samples
    last = (len(proba) - 1) // every * every
    assert auto.confidence == pytest.approx(proba[last, auto.mode_index], abs=1e-4)
    assert auto.mode == label
    np.testing.assert_allclose(commands[-20:], fitted.predict(X[rows], task=label)[-20:],
                               atol=1e-4)


def test_single_model_artifact_records_one_member(three_tasks, tmp_path):
    X, y, _, _ = three_tasks
    est = incremental().fit(X[:300], y[:300])
    assert export_model(est, tmp_path / "one.onnx")["members"] == 1


def test_eager_streaming_points_to_the_artifact(fitted):
    with pytest.raises(TypeError, match="export_model"):
        StreamingPredictor(fitted, task=fitted.tasks_[0])


def test_a_search_routes_task_and_tunes_the_member(three_tasks):
    import sklearn
    from sklearn.model_selection import GridSearchCV, KFold

    X, y, task, sequence = three_tasks
    # Trials of every task in both folds: the first half of each trial, then the second.
    halves = [np.flatnonzero(sequence == s) for s in dict.fromkeys(sequence)]
    order = np.concatenate([h[: len(h) // 2] for h in halves] + [h[len(h) // 2:] for h in halves])
    X, y, task, sequence = X[order], y[order], task[order], sequence[order]
    sequence = sequence.astype(object) + np.where(np.arange(len(X)) < len(X) // 2, "a", "b")
    with sklearn.config_context(enable_metadata_routing=True):
        ens = (SeedEnsembleRegressor(incremental(recognizer=None), n_members=2, random_state=0)
               .set_fit_request(task=True, sequence=True)
               .set_score_request(task=True, sequence=True))
        search = GridSearchCV(ens, {"estimator__window": [4, 8]}, cv=KFold(2))
        search.fit(X, y, task=task, sequence=sequence)
    assert set(search.best_estimator_.tasks_) == set(task)
    assert {m.window for m in search.best_estimator_.members_} == {
        search.best_params_["estimator__window"]}
    assert np.isfinite(search.cv_results_["mean_test_score"]).all()


def test_members_trained_in_parallel_are_the_same(three_tasks, fitted):
    X, _, task, sequence = three_tasks
    parallel = learn_in_order(clone(fitted).set_params(n_jobs=2), three_tasks)
    np.testing.assert_array_equal(parallel.predict(X, task=task, sequence=sequence),
                                  fitted.predict(X, task=task, sequence=sequence))
    np.testing.assert_array_equal(parallel.predict_task_proba(X, sequence=sequence),
                                  fitted.predict_task_proba(X, sequence=sequence))


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_input_is_predicted_between_the_members(fitted, data):
    n = data.draw(st.integers(1, 40))
    X = data.draw(arrays(np.float64, (n, fitted.n_features_in_),
                         elements=st.floats(-5, 5, allow_nan=False)))
    label = data.draw(st.sampled_from(fitted.tasks_))
    members = np.array([m.predict(X, task=label) for m in fitted.members_])
    pred = fitted.predict(X, task=label)
    np.testing.assert_allclose(pred, members.mean(axis=0))
    assert np.all(members.min(axis=0) - 1e-9 <= pred)
    assert np.all(pred <= members.max(axis=0) + 1e-9)


def test_save_and_load_keep_the_ensembles_own_parameters(fitted, tmp_path):
    import copy

    path = tmp_path / "parallel.pt"
    save_model(copy.deepcopy(fitted).set_params(n_jobs=2), path)
    loaded = load_model(path)
    assert loaded.get_params(deep=False)["n_jobs"] == 2
    assert loaded.estimator.get_params() == fitted.estimator.get_params()
