"""The strategy contract, for every registered strategy: scikit-learn parameters (clone,
get/set_params, validated constraints), fitted state made by ``initialize``, the estimator
fitting a clone, and every strategy with every backbone through TaskIncrementalRegressor."""

import inspect

import numpy as np
import pytest
import torch
from sklearn.base import BaseEstimator, clone
from sklearn.utils._param_validation import InvalidParameterError

from skprospective.nn import BACKBONES
from skprospective.strategies import (
    EWC,
    GEM,
    PNN,
    SI,
    STRATEGIES,
    FineTuning,
    GaussianNoiseRehearsal,
    MatchedNoise,
    Prospective,
    Replay,
    Strategy,
    quadratic_penalty,
)
from tests.helpers import fast_strategy, incremental, learn, task_parts

NAMES = sorted(STRATEGIES)

#: A valid, non-default value for every constructor parameter.
NON_DEFAULT = {
    "none": {},
    "replay": {},
    "ewc": {"ewc_lambda": 7.0, "decay": 0.5, "fisher_samples": 20, "fisher_batch_size": 16},
    "si": {"si_lambda": 3.0, "xi": 0.2},
    "gem": {"memory_strength": 0.1, "memory_batch_size": 7},
    "pnn": {"lateral": "features"},
    "noise": {"scale": 0.25, "noisy_fraction": 0.3, "where": "window", "budget": "shared"},
    "prospective": {"dynamics_hidden": 8, "dynamics_epochs": 2, "dynamics_lr": 1e-2,
                    "imagined_fraction": 0.3, "horizon": 2, "dynamics_history": 2,
                    "n_dynamics": 2, "dynamics_rollout": 3, "max_disagreement": 0.5,
                    "budget": "shared", "imagine_if": "always"},
    "matched_noise": {"dynamics_hidden": 8, "dynamics_epochs": 2, "dynamics_lr": 1e-2,
                      "imagined_fraction": 0.3, "horizon": 2, "dynamics_history": 2,
                      "n_dynamics": 2, "dynamics_rollout": 3, "max_disagreement": 0.5,
                      "budget": "shared", "imagine_if": "always"},
}
NON_DEFAULT_OBJECT = {"prospective": {"coupling"}, "matched_noise": {"coupling"}}

#: An invalid value for every constructor parameter (refused when an estimator is fitted).
INVALID = {
    "none": {},
    "replay": {},
    "ewc": {"ewc_lambda": -1, "decay": 2.0, "fisher_samples": 0, "fisher_batch_size": 0},
    "si": {"si_lambda": -1, "xi": 0.0},
    "gem": {"memory_strength": -1, "memory_batch_size": 0},
    "pnn": {"lateral": "diagonal"},
    "noise": {"scale": -1, "noisy_fraction": 2, "where": "all", "budget": "more"},
    "prospective": {"dynamics_hidden": 0, "dynamics_epochs": 0, "dynamics_lr": 0.0,
                    "imagined_fraction": 1.5, "horizon": 0, "coupling": object(),
                    "dynamics_history": 0, "n_dynamics": 0, "dynamics_rollout": 0,
                    "max_disagreement": 0.0, "budget": "more", "imagine_if": "never"},
    "matched_noise": {"dynamics_hidden": 0, "dynamics_epochs": 0, "dynamics_lr": 0.0,
                      "imagined_fraction": 1.5, "horizon": 0, "coupling": object(),
                      "dynamics_history": 0, "n_dynamics": 0, "dynamics_rollout": 0,
                      "max_disagreement": 0.0, "budget": "more", "imagine_if": "never"},
}

#: What initialize() creates (the public fitted attributes).
FITTED = {
    "none": set(), "replay": set(), "pnn": set(), "noise": set(),
    "ewc": {"fisher_", "anchor_"},
    "si": {"omega_", "anchor_"},
    "gem": {"memory_", "n_projected_", "n_checked_"},
    "prospective": {"dynamics_", "dynamics_sensitivity_", "responds_", "dynamics_skill_",
                      "couplings_"},
    "matched_noise": {"dynamics_", "dynamics_sensitivity_", "responds_", "dynamics_skill_",
                      "couplings_"},
}

#: The declared needs of each strategy.
FLAGS = {  # uses_rehearsal, trains_on_rehearsal, rehearsal_depends_on_model
    "none": (False, True, False), "ewc": (False, True, False), "si": (False, True, False),
    "pnn": (False, True, False), "replay": (True, True, False), "noise": (True, True, False),
    "gem": (True, False, False), "prospective": (True, True, True),
    "matched_noise": (True, True, True),
}


def fitted_attributes(obj):
    return {k for k in vars(obj) if k.endswith("_") and not k.startswith("_")}


def test_every_strategy_is_registered():
    assert STRATEGIES == {
        "none": FineTuning, "replay": Replay, "prospective": Prospective,
        "matched_noise": MatchedNoise, "noise": GaussianNoiseRehearsal, "ewc": EWC, "si": SI,
        "gem": GEM, "pnn": PNN,
    }
    for cls in STRATEGIES.values():
        assert issubclass(cls, Strategy) and issubclass(cls, BaseEstimator)
        assert not hasattr(cls, "name")  # the registry's key is the only short name
    # the tables above cover every strategy (a new one must be added to them)
    for table in (NON_DEFAULT, INVALID, FITTED, FLAGS):
        assert set(table) == set(STRATEGIES)


@pytest.mark.parametrize("name", NAMES)
def test_clone_keeps_the_parameters(name):
    cls = STRATEGIES[name]
    original = cls(**NON_DEFAULT[name])
    copy = clone(original)
    assert type(copy) is cls and copy is not original
    assert copy.get_params() == original.get_params() == {**cls().get_params(), **NON_DEFAULT[name]}
    fast = fast_strategy(cls)
    assert clone(fast).get_params() == {**cls().get_params(), **cls._get_test_params()}


@pytest.mark.parametrize("name", NAMES)
def test_get_params_and_set_params_round_trip(name):
    cls = STRATEGIES[name]
    params = cls().get_params()
    assert list(params) == sorted(inspect.signature(cls).parameters)
    assert set(NON_DEFAULT[name]) | NON_DEFAULT_OBJECT.get(name, set()) == set(params)
    changed = cls().set_params(**NON_DEFAULT[name])
    assert changed.get_params() == {**params, **NON_DEFAULT[name]}
    assert cls(**changed.get_params()).get_params() == changed.get_params()
    for key, value in NON_DEFAULT[name].items():
        assert getattr(changed, key) == value
    if params:
        with pytest.raises(ValueError, match="Invalid parameter"):
            cls().set_params(no_such_parameter=1)


@pytest.mark.parametrize("name", NAMES)
def test_fitted_attributes_exist_only_after_initialize(name):
    strategy = fast_strategy(name)
    assert fitted_attributes(strategy) == set()
    assert strategy.initialize() is strategy
    assert fitted_attributes(strategy) == FITTED[name]
    # initialize() resets: a second call leaves no state behind.
    if "fisher_" in FITTED[name]:
        strategy.fisher_["w"] = torch.ones(1)
        assert strategy.initialize().fisher_ == {}
    assert fitted_attributes(clone(strategy)) == set()  # clone copies parameters only


@pytest.mark.parametrize("name", NAMES)
def test_declared_capabilities(name):
    strategy = STRATEGIES[name]()
    flags = (strategy.uses_rehearsal, strategy.trains_on_rehearsal,
             strategy.rehearsal_depends_on_model)
    assert flags == FLAGS[name]
    horizon = 3 if "horizon" in strategy.get_params() else 1
    assert STRATEGIES[name](**({"horizon": 3} if horizon == 3 else {})).rehearsal_horizon == horizon


@pytest.mark.parametrize("name", NAMES)
def test_every_parameter_has_a_constraint(name):
    cls = STRATEGIES[name]
    assert set(cls._parameter_constraints) == set(cls._get_param_names())
    assert set(INVALID[name]) == set(cls._get_param_names())


@pytest.mark.parametrize("name, parameter, value", [
    (name, parameter, value) for name in NAMES for parameter, value in INVALID[name].items()
])
def test_an_invalid_value_is_refused_when_an_estimator_is_fitted(gait, name, parameter, value):
    strategy = STRATEGIES[name](**{parameter: value})  # the constructor only stores it
    assert getattr(strategy, parameter) is value
    X, y, s = next(iter(task_parts(gait).values()))
    for method in ("fit", "partial_fit"):
        est = incremental(strategy=strategy)
        with pytest.raises(InvalidParameterError,
                           match=f"The '{parameter}' parameter of {STRATEGIES[name].__name__}"):
            getattr(est, method)(X, y, sequence=s)
        assert not hasattr(est, "module_") and not hasattr(est, "strategy_")


@pytest.mark.parametrize("name", NAMES)
def test_the_estimator_fits_a_clone_so_one_object_serves_two_estimators(gait, name):
    shared = fast_strategy(name)
    a, b = incremental(strategy=shared), incremental(strategy=shared, random_state=1)
    reference = incremental(strategy=fast_strategy(name))
    parts = list(task_parts(gait).items())
    # Interleaved, and b learns the tasks in the opposite order: shared state would show.
    for (label, (X, y, s)), (other, (Xo, yo, so)) in zip(parts[:2], parts[::-1][:2]):
        a.partial_fit(X, y, task=label, sequence=s)
        b.partial_fit(Xo, yo, task=other, sequence=so)
        reference.partial_fit(X, y, task=label, sequence=s)
    assert a.strategy is shared and b.strategy is shared
    assert a.strategy_ is not shared and b.strategy_ is not shared
    assert a.strategy_ is not b.strategy_
    assert fitted_attributes(shared) == set()
    assert a.strategy_.get_params() == b.strategy_.get_params() == shared.get_params()
    assert fitted_attributes(a.strategy_) == FITTED[name]
    for label, (X, _, s) in parts[:2]:
        np.testing.assert_array_equal(a.predict(X, task=label, sequence=s),
                                      reference.predict(X, task=label, sequence=s))


def test_quadratic_penalty_counts_only_parameters_with_an_importance():
    module = torch.nn.Linear(2, 1)
    anchor = {n: p.detach().clone() for n, p in module.named_parameters()}
    importance = {"weight": torch.tensor([[1.0, 3.0]])}
    assert float(quadratic_penalty(module, importance, anchor).detach()) == 0.0
    with torch.no_grad():
        module.weight += torch.tensor([[0.5, -1.0]])
        module.bias += 10.0  # no importance: free to move
    assert float(quadratic_penalty(module, importance, anchor).detach()) == pytest.approx(
        1.0 * 0.25 + 3.0 * 1.0)


def test_a_new_strategy_overrides_only_the_hooks_it_needs(gait):
    class CountSteps(Strategy):
        def __init__(self, every=1):
            self.every = every

        def initialize(self):
            self.steps_ = 0
            return self

        def on_step(self, module):
            self.steps_ += 1

    est = learn(incremental(strategy=CountSteps()), gait, n_tasks=2)
    batches = sum(1 for history in est.history_ for epoch in history
                  for batch in epoch["batches"] if "train_loss" in batch)
    assert est.strategy_.steps_ == batches > 0
    assert est.buffer_ is None  # no rehearsal declared, none kept


# ------------------------------------------------- every strategy with every backbone

TINY = {  # about the same small size for every backbone, to keep the grid fast
    "tcn": {"channels": 8},
    "lstm": {"hidden_size": 8},
    "transformer": {"d_model": 8, "nhead": 2, "dim_feedforward": 16},
    "mlp": {"hidden": 16, "out_features": 8},
    "linear": {"out_features": 8},
}


@pytest.mark.parametrize("backbone", sorted(BACKBONES))
@pytest.mark.parametrize("name", NAMES)
def test_three_tasks_in_sequence(gait, name, backbone):
    est = incremental(strategy=fast_strategy(name), backbone=backbone,
                      backbone_params=TINY[backbone], max_epochs=1)
    learn(est, gait)
    assert len(est.tasks_) == 3
    for label, (X, y, s) in task_parts(gait).items():
        pred = est.predict(X, task=label, sequence=s)
        assert pred.shape == y.shape and np.isfinite(pred).all()


@pytest.mark.parametrize("name", NAMES)
def test_joint_fit(gait, name):
    X, y, task, sequence = gait
    est = incremental(strategy=fast_strategy(name)).fit(X, y, task=task, sequence=sequence)
    assert est.tasks_ == list(dict.fromkeys(task))
    assert np.isfinite(est.predict(X, task=task, sequence=sequence)).all()
