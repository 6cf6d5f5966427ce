"""What every task-incremental estimator shares (``_BaseTaskIncremental``): heads, the
rehearsal budget, joint and sequential fit, outputs, seeding, transform and gradients."""

import copy
import warnings

import numpy as np
import pytest
import torch
from sklearn.utils._param_validation import InvalidParameterError
from skorch.callbacks import Callback

from skprospective import ProspectiveRehearsalRegressor, TaskIncrementalRegressor
from skprospective.strategies import EWC, GEM, FineTuning, Prospective, Replay
from tests.helpers import (
    assert_same_state,
    fast_strategy,
    incremental,
    learn,
    make_gait,
    prospective,
    task_parts,
)


def test_a_new_head_per_new_task_and_old_heads_stay(gait):
    est = incremental()
    parts = task_parts(gait)
    labels = list(parts)
    learn(est, gait, n_tasks=1)
    first_head = est.module_.heads[0]
    assert len(est.module_.heads) == 1
    for i in range(2, len(labels) + 1):
        learn(est, gait, n_tasks=i, start=i - 1)
        assert len(est.module_.heads) == i
    assert est.module_.heads[0] is first_head
    assert est.tasks_ == labels
    # Relearning a seen task adds no head.
    Xt, yt, st = parts[labels[-1]]
    est.partial_fit(Xt, yt, task=labels[-1], sequence=st)
    assert len(est.module_.heads) == len(labels)


def test_shared_head_variant_has_one_head(gait):
    est = learn(incremental(head="shared"), gait)
    assert len(est.module_.heads) == 1 and len(est.tasks_) == 3
    X = gait[0][:50]
    np.testing.assert_allclose(est.predict(X), est.predict(X, task=est.tasks_[1]))


@pytest.mark.parametrize("strategy", [Replay(), fast_strategy(Prospective, budget="shared")],
                         ids=["replay", "prospective_shared"])
def test_rehearsal_never_exceeds_its_bound(gait, strategy):
    est = incremental(strategy=strategy, rehearsal_size=90)
    for n in (1, 2, 3):
        learn(est, gait, n_tasks=n, start=n - 1)
        sizes = {k: len(v[0]) for k, v in est.rehearsal_samples_.items()}
        assert sum(sizes.values()) <= 90
        assert len(set(sizes.values())) == 1  # task-balanced
    assert sum(len(v[0]) for v in est.rehearsal_samples_.values()) == 90


def test_extra_budget_adds_the_imagined_share_on_top_of_replay(gait):
    est = incremental(strategy=fast_strategy(Prospective, budget="extra",
                                             imagine_if="always", imagined_fraction=0.5),
                      rehearsal_size=90)
    learn(est, gait, n_tasks=1)
    replay = incremental(strategy=Replay(), rehearsal_size=90)
    learn(replay, gait, n_tasks=1)
    [(windows, _)] = est.rehearsal_samples_.values()
    [(originals, _)] = replay.rehearsal_samples_.values()
    assert len(originals) == 90 and len(windows) == 90 + 45


def test_a_rehearsal_budget_below_the_number_of_tasks_warns(gait):
    est = incremental(strategy=Replay(), rehearsal_size=2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        learn(est, gait, n_tasks=2)  # 2 // 2 = 1 sample each: no warning yet
    assert all(len(v) for v in est.rehearsal_samples_.values())
    with pytest.warns(UserWarning, match="rehearsal_size=2 is smaller than the number"):
        learn(est, gait, start=2)
    assert est.buffer_.quota() == 0


@pytest.mark.parametrize("pool", ["validation", "all"])
def test_rehearsal_pool_chooses_the_offered_steps(gait, pool):
    est = incremental(strategy=Replay(), rehearsal_pool=pool)
    learn(est, gait, n_tasks=1)
    label = est.tasks_[0]
    Xt = task_parts(gait)[label][0]
    n_valid = int(round(len(Xt) * est.validation_fraction))
    assert est.buffer_.offered[label] == (n_valid if pool == "validation" else len(Xt))


def test_per_sample_task_array_equals_one_call_per_task(gait):
    X, y, task, sequence = gait
    one_call = incremental().partial_fit(X, y, task=task, sequence=sequence)
    per_task = learn(incremental(), gait)
    assert one_call.tasks_ == per_task.tasks_
    for label in one_call.tasks_:
        np.testing.assert_allclose(
            one_call.predict(X, task=label), per_task.predict(X, task=label), rtol=1e-6
        )


def test_joint_fit_learns_all_tasks_and_resets(gait):
    X, y, task, sequence = gait
    joint = incremental().fit(X, y, task=task, sequence=sequence)
    assert joint.tasks_ == list(dict.fromkeys(task))
    assert len(joint.history_) == 1
    refit = joint.fit(X, y, task=task, sequence=sequence)
    assert len(refit.history_) == 1  # fit starts afresh
    pro = prospective().fit(X, y, task=task)
    assert len(pro.history_) == 2  # second round on the rebuilt prospective rehearsal
    assert sorted(pro.strategy_.dynamics_) == [0, 1, 2]
    for est in (joint, pro):
        assert est.score(X, y, task=task, sequence=sequence) > 0


def test_joint_fit_equals_training_on_everything_at_once(gait):
    """fit() with no rehearsal trains on the union of all tasks' training parts."""
    X, y, task, sequence = gait
    est = incremental(strategy=FineTuning()).fit(X, y, task=task, sequence=sequence)
    n_train = sum(int(round(n * 0.8)) for n in np.unique(task, return_counts=True)[1])
    first_epoch = est.history_[0][0]
    seen = sum(b.get("train_batch_size", 0) for b in first_epoch["batches"])
    assert seen == pytest.approx(n_train, abs=3)


@pytest.mark.parametrize("strategy", ["ewc", "gem", "prospective"])
def test_sequential_fit_is_partial_fit_task_by_task(gait, strategy):
    X, y, task, sequence = gait
    fitted = incremental(strategy=fast_strategy(strategy), fit_mode="sequential")
    fitted.fit(X, y, task=task, sequence=sequence)
    stepped = learn(incremental(strategy=fast_strategy(strategy)), gait)
    assert fitted.tasks_ == stepped.tasks_ == list(dict.fromkeys(task))
    for label in fitted.tasks_:
        rows = task == label
        np.testing.assert_array_equal(
            fitted.predict(X[rows], task=label, sequence=sequence[rows]),
            stepped.predict(X[rows], task=label, sequence=sequence[rows]),
        )


def test_sequential_fit_starts_from_scratch(gait):
    X, y, task, sequence = gait
    est = incremental(strategy=Replay(), fit_mode="sequential")
    first = est.fit(X, y, task=task, sequence=sequence).predict(X, task=task, sequence=sequence)
    again = est.fit(X, y, task=task, sequence=sequence).predict(X, task=task, sequence=sequence)
    np.testing.assert_array_equal(first, again)
    assert len(est.tasks_) == 3


class FailOnSecondTask(Callback):
    def __init__(self):
        self.runs = []

    def on_train_begin(self, net, **kwargs):
        self.runs.append(1)
        if len(self.runs) == 2:
            raise RuntimeError("stopped while learning the second task")


@pytest.mark.parametrize("strategy", [EWC(), GEM()], ids=["ewc", "gem"])
def test_a_failed_sequential_fit_leaves_the_previous_model(gait, strategy):
    X, y, task, sequence = gait
    est = incremental(strategy=strategy, fit_mode="sequential")
    est.fit(X[task == task[0]], y[task == task[0]], task=task[task == task[0]])
    before = est.predict(X, task=task[0])
    state = copy.deepcopy(est.strategy_.state_dict())
    est.set_params(callbacks=[FailOnSecondTask()])
    with pytest.raises(RuntimeError, match="second task"):
        est.fit(X, y, task=task, sequence=sequence)
    assert est.tasks_ == [task[0]]
    np.testing.assert_array_equal(est.predict(X, task=task[0]), before)
    # The fitted strategy is the one from before the failed call, not a half-fitted one.
    assert type(est.strategy_) is type(strategy)
    assert_same_state(est.strategy_.state_dict(), state)
    assert len(est.module_.heads) == 1


def test_unknown_fit_mode_is_rejected(gait):
    X, y, task, _ = gait
    with pytest.raises(InvalidParameterError, match="fit_mode"):
        incremental(fit_mode="stepwise").fit(X, y, task=task)
    assert ProspectiveRehearsalRegressor(fit_mode="sequential").get_params()["fit_mode"] == (
        "sequential")


def test_multi_output_targets(gait):
    X, y, task, sequence = gait
    Y = np.c_[y, -y]
    est = incremental().fit(X, Y, task=task)
    assert est.n_outputs_ == 2
    assert est.predict(X[:7], task=task[:7]).shape == (7, 2)
    with pytest.raises(ValueError, match="output"):
        est.partial_fit(X, y, task=task)


def test_same_random_state_same_predictions(gait):
    X = gait[0]
    a = learn(prospective(), gait)
    b = learn(prospective(), gait)
    c = learn(prospective(random_state=1), gait)
    label = a.tasks_[0]
    np.testing.assert_array_equal(a.predict(X, task=label), b.predict(X, task=label))
    assert not np.allclose(a.predict(X, task=label), c.predict(X, task=label))


def test_training_does_not_touch_the_global_torch_rng(gait):
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    Xt, yt, st = next(iter(task_parts(gait).values()))
    incremental().partial_fit(Xt, yt)
    torch.testing.assert_close(torch.rand(3), expected)


def test_transform_gives_backbone_features(gait):
    X = gait[0]
    est = learn(incremental(), gait)
    feats = est.transform(X)
    assert feats.shape == (len(X), est.module_.backbone.out_features)
    assert np.isfinite(feats).all()


def test_input_gradient_matches_finite_differences(gait):
    X, y, task, sequence = gait
    est = incremental().fit(X, y, task=task)
    Xs, ys = X[:40], y[:40]
    grad = est.input_gradient(Xs, ys, task=task[:40])
    assert grad.shape == Xs.shape

    def loss(Xp):
        pred = est.predict(Xp, task=task[:40])
        return np.sum(((pred - ys) / est.y_scale_[0]) ** 2)

    h = 1e-2 * est.x_scale_
    for i, j in [(5, 0), (20, 3), (39, 5), (30, 1)]:
        e = np.zeros_like(Xs)
        e[i, j] = h[j]
        numeric = (loss(Xs + e) - loss(Xs - e)) / (2 * h[j])
        assert grad[i, j] == pytest.approx(numeric, rel=0.1, abs=1e-3 / est.x_scale_[j])


@pytest.mark.parametrize("cls", [TaskIncrementalRegressor, ProspectiveRehearsalRegressor])
def test_test_parameters_are_small_budgets(cls):
    # The fast budgets the whole suite uses come from here (and the strategies' own).
    default, checks = cls._get_test_params(), cls._get_test_params("checks")
    assert {k: default[k] for k in ("window", "max_epochs", "min_steps", "batch_size",
                                    "random_state", "recognizer_epochs")} == {
        "window": 8, "max_epochs": 2, "min_steps": 0, "batch_size": 64, "random_state": 0,
        "recognizer_epochs": 5}
    assert {k: checks[k] for k in ("window", "max_epochs", "min_steps", "batch_size",
                                   "random_state")} == {
        "window": 3, "max_epochs": 2, "min_steps": 0, "batch_size": 32, "random_state": 0}
    extra = {"dynamics_epochs": 2} if cls is ProspectiveRehearsalRegressor else {}
    assert set(default) == {"window", "max_epochs", "min_steps", "batch_size",
                            "random_state", "recognizer_epochs", *extra}
    for params in (default, checks):
        assert cls(**params).get_params()["max_epochs"] == 2  # valid constructor arguments


class _ThreadsDuringFit(Callback):
    """Records torch's intra-op thread count at the start of every training run."""

    def __init__(self, seen):
        self.seen = seen

    def on_train_begin(self, net, **kwargs):
        self.seen.append(torch.get_num_threads())


@pytest.mark.parametrize("n_threads, expected", [("auto", 1), (2, 2), (1, 1)])
def test_thread_policy_holds_during_fit_and_is_undone_after(n_threads, expected):
    X, y, task, sequence = make_gait()
    seen = []
    before = torch.get_num_threads()
    torch.set_num_threads(3)
    try:
        est = incremental(n_threads=n_threads, callbacks=[_ThreadsDuringFit(seen)])
        est.partial_fit(X[task == task[0]], y[task == task[0]])
        assert seen and set(seen) == {expected}
        assert torch.get_num_threads() == 3  # the caller's setting is back
        est.predict(X[:10])
        assert torch.get_num_threads() == 3
    finally:
        torch.set_num_threads(before)


def test_thread_policy_none_leaves_torch_alone():
    X, y, task, sequence = make_gait()
    seen = []
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        incremental(n_threads=None, callbacks=[_ThreadsDuringFit(seen)]).fit(X[:200], y[:200])
        assert set(seen) == {2}
    finally:
        torch.set_num_threads(before)


def test_thread_policy_is_restored_after_a_failed_fit():
    X, y, task, sequence = make_gait()
    before = torch.get_num_threads()
    torch.set_num_threads(3)
    try:
        with pytest.raises(ValueError):
            incremental(window=10_000).fit(X[:200], y[:200])
        assert torch.get_num_threads() == 3
    finally:
        torch.set_num_threads(before)
