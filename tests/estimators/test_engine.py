"""The training loop: user callbacks, early stopping, optimisers, divergence, mini-batches."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from skorch.callbacks import Callback
from skorch.dataset import Dataset

from skprospective import TaskIncrementalRegressor
from skprospective.estimators import TrainingDivergedError
from skprospective.estimators._engine import TensorBatches
from skprospective.strategies import EWC
from tests.helpers import incremental, learn, make_gait, task_parts


def test_user_callbacks_are_called(gait):
    class CountEpochs(Callback):
        def initialize(self):
            self.epochs = getattr(self, "epochs", 0)
            return self

        def on_epoch_end(self, net, **kwargs):
            self.epochs += 1

    counter = CountEpochs()
    est = learn(incremental(callbacks=[counter]), gait)
    assert counter.epochs == sum(len(h) for h in est.history_) >= 3


def test_early_stopping_uses_patience(gait):
    est = incremental(max_epochs=200, patience=2)
    Xt, yt, st_ = next(iter(task_parts(gait).values()))
    est.partial_fit(Xt, yt, sequence=st_)
    assert len(est.history_[0]) < 200


def test_paper_optimiser_settings_are_reachable(gait):
    est = incremental(optimizer="sgd", lr=1e-4, momentum=0.9, batch_size=100)
    Xt, yt, st_ = next(iter(task_parts(gait).values()))
    est.partial_fit(Xt, yt, sequence=st_)
    assert np.isfinite(est.predict(Xt)).all()


def test_diverging_training_is_a_clear_error_and_leaves_the_model_as_it_was(gait):
    X = gait[0]
    parts = task_parts(gait)
    labels = list(parts)
    est = learn(incremental(), gait, n_tasks=1)
    before = est.predict(X, task=labels[0])
    est.set_params(optimizer="sgd", lr=1e12)
    Xt, yt, st_ = parts[labels[1]]
    with pytest.raises(TrainingDivergedError, match="lower `lr`"):
        est.partial_fit(Xt * 1e6, yt, task=labels[1], sequence=st_)
    assert est.tasks_ == [labels[0]]
    assert len(est.module_.heads) == 1
    np.testing.assert_array_equal(est.predict(X, task=labels[0]), before)


def test_regularisers_diverging_raise_not_nan(gait):
    est = incremental(strategy=EWC(ewc_lambda=1e12), optimizer="sgd", lr=0.1)
    learn(est, gait, n_tasks=1)
    # The message names the penalty weight as a search would reach it.
    with pytest.raises(TrainingDivergedError, match="strategy__ewc_lambda"):
        learn(est, gait, n_tasks=2, start=1)
    assert est.tasks_ == [est.tasks_[0]]  # the failed call left the estimator as it was
    torch.testing.assert_close(est.strategy_.anchor_["heads.0.net.0.weight"],
                               est.module_.heads[0].net[0].weight.detach())


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 300), batch_size=st.integers(1, 64), shuffle=st.booleans(),
       seed=st.integers(0, 2**16))
def test_tensor_batches_cover_every_row_once(n, batch_size, shuffle, seed):
    X = {"windows": torch.arange(n, dtype=torch.float32)[:, None],
         "task": torch.arange(n) % 3}
    y = torch.arange(n, dtype=torch.float32)[:, None]
    batches = TensorBatches(Dataset(X, y), batch_size, shuffle=shuffle)
    torch.manual_seed(seed)
    seen = list(batches)
    assert len(seen) == len(batches) == -(-n // batch_size)
    rows = torch.cat([xb["windows"][:, 0] for xb, _ in seen])
    assert sorted(rows.tolist()) == list(range(n))
    for xb, yb in seen:  # every key and the target are sliced alike
        assert torch.equal(xb["windows"][:, 0], yb[:, 0])
        assert torch.equal(xb["task"], xb["windows"][:, 0].long() % 3)
    if not shuffle:
        assert rows.tolist() == list(range(n))


def test_min_steps_lengthens_short_tasks_and_early_stopping_waits_for_it():
    X, y, task, sequence = make_gait()
    rows = task == task[0]
    short = incremental(max_epochs=2).partial_fit(X[rows], y[rows])
    assert len(short.history_[0]) == 2
    n_batches = int(np.ceil(int(round(rows.sum() * 0.8)) / 64))
    long = incremental(max_epochs=2, min_steps=40 * n_batches, patience=1).partial_fit(
        X[rows], y[rows])
    # patience=1 would stop after one epoch without improvement; it may not before the
    # minimum number of steps has been taken.
    assert len(long.history_[0]) >= 40
    assert incremental(min_steps=0).get_params()["min_steps"] == 0


@pytest.mark.parametrize("max_epochs, expected", [(30, 2000), (3, 200), (1, 67), (45, 3000)])
def test_auto_min_steps_is_2000_at_the_default_budget_and_scales_with_it(max_epochs, expected):
    assert TaskIncrementalRegressor().get_params()["min_steps"] == "auto"
    est = TaskIncrementalRegressor(max_epochs=max_epochs)
    assert est._min_steps() == expected
    assert TaskIncrementalRegressor(max_epochs=max_epochs, min_steps=5)._min_steps() == 5


def test_auto_min_steps_trains_a_short_task_for_its_steps():
    X, y, task, sequence = make_gait()
    rows = task == task[0]
    est = incremental(max_epochs=1, min_steps="auto", patience=1).partial_fit(X[rows], y[rows])
    n_batches = int(np.ceil(int(round(rows.sum() * 0.8)) / 64))
    assert len(est.history_[0]) == int(np.ceil(67 / n_batches))  # early stopping waited


def _rates(history):
    return [row["event_lr"] for row in history] if "event_lr" in history[0] else None


def test_constant_rate_is_the_default_and_records_no_schedule(gait):
    assert TaskIncrementalRegressor().get_params()["lr_schedule"] == "constant"
    est = learn(incremental(), gait, n_tasks=1)
    assert _rates(est.history_[0]) is None


def test_cosine_schedule_anneals_each_task_from_lr_towards_zero(gait):
    est = learn(incremental(max_epochs=8, patience=50, lr=2e-3, lr_schedule="cosine"),
                gait, n_tasks=2)
    assert len(est.history_) == 2
    for history in est.history_:  # every task's run starts again at lr
        rates = _rates(history)
        assert rates[0] == pytest.approx(2e-3)
        assert all(b < a for a, b in zip(rates, rates[1:]))
        assert rates[-1] < 0.05 * 2e-3


def test_plateau_schedule_halves_the_rate_when_the_validation_loss_stalls():
    X, y, task, sequence = make_gait()
    rows = task == task[0]
    noise = np.random.default_rng(0).normal(size=rows.sum())  # nothing to learn: it stalls
    n_batches = int(np.ceil(int(round(rows.sum() * 0.8)) / 64))
    est = incremental(max_epochs=2, min_steps=30 * n_batches, patience=4,
                      lr_schedule="plateau").partial_fit(X[rows], noise)
    rates = np.array(_rates(est.history_[0]))
    assert len(rates) >= 30
    assert rates[0] == pytest.approx(1e-3)
    assert (np.diff(rates) <= 0).all()
    assert rates[-1] < rates[0]
    halvings = np.log2(rates[0] / rates)
    np.testing.assert_allclose(halvings, np.round(halvings), atol=1e-9)


def test_unknown_lr_schedule_is_a_clear_error(gait):
    with pytest.raises(ValueError, match="lr_schedule"):
        learn(incremental(lr_schedule="linear"), gait, n_tasks=1)


def test_previous_head_init_starts_a_new_task_from_the_last_trained_head(gait):
    labels = list(task_parts(gait))
    X = gait[0][:50]
    est = learn(incremental(head_init="previous"), gait, n_tasks=1)
    random = learn(incremental(), gait, n_tasks=1)
    # The first task is learned alike either way (the same random stream).
    np.testing.assert_array_equal(est.predict(X, task=labels[0]),
                                  random.predict(X, task=labels[0]))
    first_head = [p.detach().clone() for p in est.module_.heads[0].parameters()]
    for model in (est, random):  # lr this small leaves the second head where it started
        learn(model.set_params(lr=1e-12), gait, n_tasks=2, start=1)
    for a, b in zip(first_head, est.module_.heads[1].parameters()):
        torch.testing.assert_close(b.detach(), a, rtol=0, atol=1e-6)
    assert not torch.allclose(random.module_.heads[1].net[0].weight,
                              random.module_.heads[0].net[0].weight)
