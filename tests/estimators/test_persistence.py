"""save_model / load_model (no pickled code) and pickling: the same model comes back."""

import pickle

import numpy as np
import pytest
import torch
from sklearn.base import clone

from skprospective import ProspectiveRehearsalRegressor, load_model, save_model
from skprospective.estimators import load_model as load_model_from_estimators
from skprospective.estimators import save_model as save_model_from_estimators
from skprospective.estimators._persistence import fitted_state, restore_fitted_state
from skprospective.strategies import EWC, GEM, STRATEGIES, Prospective, Replay
from tests.helpers import (
    assert_same_state,
    fast_strategy,
    incremental,
    learn,
    prospective,
    task_parts,
)


class Still:
    """A coupling that keeps the recorded next sample."""

    memory = 1

    def next_sample(self, x, command, x_next, deviations, position):
        return x_next


def test_one_function_behind_both_import_paths():
    assert save_model is save_model_from_estimators and load_model is load_model_from_estimators


def test_pickle_and_save_model_round_trips(gait, tmp_path):
    X = gait[0]
    est = learn(prospective(), gait)
    label = est.tasks_[1]
    expected = est.predict(X, task=label)
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(est)).predict(X, task=label), expected)
    save_model(est, tmp_path / "model.pt")
    loaded = load_model(tmp_path / "model.pt")
    assert type(loaded) is ProspectiveRehearsalRegressor
    assert loaded.get_params() == est.get_params()
    np.testing.assert_array_equal(loaded.predict(X, task=label), expected)
    assert loaded.tasks_ == est.tasks_
    for k in est.rehearsal_samples_:
        torch.testing.assert_close(loaded.rehearsal_samples_[k][0], est.rehearsal_samples_[k][0])
    # A loaded model keeps learning.
    Xt, yt, st = task_parts(gait)[label]
    loaded.partial_fit(Xt, yt, task="again")
    assert loaded.tasks_[-1] == "again"


@pytest.mark.parametrize("strategy, fitted", [
    (EWC(ewc_lambda=5.0), ("fisher_", "anchor_")),
    (GEM(), ("memory_",)),
], ids=["ewc", "gem"])
def test_a_strategy_object_survives_save_and_load(gait, tmp_path, strategy, fitted):
    X, _, task, sequence = gait
    est = learn(incremental(strategy=strategy), gait, n_tasks=2)
    save_model(est, tmp_path / "model.pt")
    loaded = load_model(tmp_path / "model.pt")
    assert type(loaded.strategy) is type(strategy) and loaded.strategy is not strategy
    assert loaded.strategy.get_params() == strategy.get_params()
    if isinstance(strategy, EWC):
        assert loaded.strategy.ewc_lambda == 5.0
    assert type(loaded.strategy_) is type(strategy)
    assert not any(hasattr(loaded.strategy, name) for name in fitted)  # configured, not fitted
    for name in fitted:
        assert_same_state(getattr(loaded.strategy_, name), getattr(est.strategy_, name))
    for label in est.tasks_:
        rows = task == label
        np.testing.assert_array_equal(
            loaded.predict(X[rows], task=label, sequence=sequence[rows]),
            est.predict(X[rows], task=label, sequence=sequence[rows]))
    assert set(loaded.get_params()) == set(est.get_params())


@pytest.mark.parametrize("name", sorted(STRATEGIES))
def test_save_load_then_learning_on_gives_the_same_model(gait, tmp_path, name):
    est = learn(incremental(strategy=fast_strategy(name)), gait, n_tasks=2)
    save_model(est, tmp_path / "model.pt")
    loaded = load_model(tmp_path / "model.pt")
    learn(est, gait, start=2)
    learn(loaded, gait, start=2)
    for label, (X, _, s) in task_parts(gait).items():
        np.testing.assert_allclose(loaded.predict(X, task=label, sequence=s),
                                   est.predict(X, task=label, sequence=s), rtol=1e-5,
                                   atol=1e-6)


def test_fitted_state_restores_an_unfitted_clone(gait):
    est = learn(incremental(strategy=Replay()), gait, n_tasks=2)
    state = fitted_state(est)
    restored = restore_fitted_state(clone(est), state)
    X = gait[0]
    for label in est.tasks_:
        np.testing.assert_array_equal(restored.predict(X, task=label), est.predict(X, task=label))
    assert_same_state(fitted_state(restored), state)
    assert_same_state(restored.buffer_.state_dict(), est.buffer_.state_dict())


def test_load_model_refuses_other_files(tmp_path):
    torch.save({"weights": torch.zeros(2)}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not an skprospective model"):
        load_model(tmp_path / "other.pt")


@pytest.mark.parametrize("renamed", ["estimator", "strategy"])
def test_load_model_names_a_class_this_version_does_not_know(gait, tmp_path, renamed):
    # A file from a newer (or foreign) version whose estimator or strategy class is unknown.
    est = learn(incremental(strategy=Replay()), gait, n_tasks=1)
    save_model(est, tmp_path / "model.pt")
    archive = torch.load(tmp_path / "model.pt", weights_only=True)
    if renamed == "estimator":
        archive["class"] = "FutureRegressor"
    else:
        archive["params"]["strategy"]["class"] = "FutureStrategy"
    torch.save(archive, tmp_path / "future.pt")
    name = "FutureRegressor" if renamed == "estimator" else "FutureStrategy"
    with pytest.raises(ValueError, match=f"cannot be loaded: .*{renamed} '{name}'.*does not know"):
        load_model(tmp_path / "future.pt")


def test_save_model_refuses_strategies_it_cannot_rebuild(gait, tmp_path):
    class Custom(Replay):
        pass

    est = learn(incremental(strategy=Custom()), gait, n_tasks=1)
    with pytest.raises(TypeError, match="strategies of skprospective.strategies"):
        save_model(est, tmp_path / "custom.pt")


def test_long_horizon_buffer_survives_save_and_load(gait, tmp_path):
    est = learn(prospective(horizon=3), gait)
    save_model(est, tmp_path / "h3.pt")
    loaded = load_model(tmp_path / "h3.pt")
    for label, items in est.buffer_.items.items():
        restored = loaded.buffer_.items[label]
        assert restored.horizon == items.horizon == 3
        np.testing.assert_array_equal(restored.paths, items.paths)
        np.testing.assert_array_equal(restored.future, items.future)


def test_save_model_drops_a_coupling_with_a_warning(gait, tmp_path):
    est = learn(prospective(), gait)
    est.set_params(coupling=Still())
    with pytest.warns(UserWarning, match="coupling"):
        save_model(est, tmp_path / "c.pt")
    assert load_model(tmp_path / "c.pt").coupling is None


def test_save_model_drops_the_coupling_of_a_strategy_object_with_a_warning(gait, tmp_path):
    est = learn(incremental(strategy=fast_strategy(Prospective, coupling=Still())), gait,
                n_tasks=1)
    with pytest.warns(UserWarning, match="strategy's coupling"):
        save_model(est, tmp_path / "c.pt")
    loaded = load_model(tmp_path / "c.pt")
    assert type(loaded.strategy) is Prospective and loaded.strategy.coupling is None
    assert est.strategy.coupling is not None  # the saved estimator is left alone
