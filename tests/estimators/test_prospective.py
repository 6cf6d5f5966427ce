"""ProspectiveRehearsalRegressor: the Prospective strategy's parameters at the top level.

Its signature is composed from Prospective's constructor and the shared base, so
``get_params``, ``clone``, ``repr`` and searches see every parameter.
"""

import inspect

import numpy as np
import pytest
from sklearn.base import clone

from skprospective import ProspectiveRehearsalRegressor, TaskIncrementalRegressor
from skprospective.estimators._base import _BaseTaskIncremental
from skprospective.strategies import Prospective
from tests.helpers import learn, prospective

BASE = [n for n in inspect.signature(_BaseTaskIncremental.__init__).parameters if n != "self"]
OWN = list(Prospective().get_params())
NON_DEFAULT_BASE = {"backbone": "mlp", "head": "shared", "window": 5, "max_epochs": 4,
                    "rehearsal_pool": "validation", "lr": 0.01, "random_state": 3}
NON_DEFAULT_OWN = {"dynamics_hidden": 8, "dynamics_epochs": 3, "imagined_fraction": 0.25,
                   "horizon": 3, "dynamics_history": 2}


def test_shared_parameters_are_those_of_task_incremental_regressor():
    assert set(TaskIncrementalRegressor().get_params()) == {"strategy", "strategy_params", *BASE}


def test_signature_lists_its_own_then_every_shared_parameter():
    signature = inspect.signature(ProspectiveRehearsalRegressor)
    own = list(inspect.signature(Prospective).parameters)
    assert list(signature.parameters) == own + BASE
    for name in BASE:
        assert signature.parameters[name].kind is inspect.Parameter.KEYWORD_ONLY
    # Its own defaults are the strategy's.
    assert {name: signature.parameters[name].default for name in own} == Prospective().get_params()
    base_defaults = inspect.signature(_BaseTaskIncremental.__init__).parameters
    for name in BASE:
        assert signature.parameters[name].default == base_defaults[name].default


def test_the_signature_is_what_the_constructor_accepts():
    signature = inspect.signature(ProspectiveRehearsalRegressor)
    positional = [p for p in signature.parameters.values()
                  if p.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD]
    defaults = [p.default for p in positional]
    ProspectiveRehearsalRegressor(*defaults)  # as many positional arguments as it says ...
    with pytest.raises(TypeError):  # ... and not one more
        ProspectiveRehearsalRegressor(*defaults, None)
    for name, parameter in signature.parameters.items():
        est = ProspectiveRehearsalRegressor(**{name: parameter.default})
        assert est.get_params()[name] == parameter.default
    with pytest.raises(TypeError):
        ProspectiveRehearsalRegressor(no_such_parameter=1)


def test_get_params_are_the_base_and_the_prospective_parameters():
    assert set(ProspectiveRehearsalRegressor().get_params()) == set(BASE) | set(OWN)
    assert set(ProspectiveRehearsalRegressor().get_params(deep=False)) == set(BASE) | set(OWN)


def test_clone_and_repr_with_non_default_parameters():
    est = ProspectiveRehearsalRegressor(**NON_DEFAULT_OWN, **NON_DEFAULT_BASE)
    expected = {**ProspectiveRehearsalRegressor().get_params(), **NON_DEFAULT_OWN,
                **NON_DEFAULT_BASE}
    assert est.get_params() == expected
    copy = clone(est)
    assert copy is not est and copy.get_params() == expected
    text = repr(est)
    for name, value in {**NON_DEFAULT_OWN, **NON_DEFAULT_BASE}.items():
        assert f"{name}={value!r}" in text
    assert "callbacks" not in text  # only what differs from the defaults
    rebuilt = eval(text, {"ProspectiveRehearsalRegressor": ProspectiveRehearsalRegressor})
    assert rebuilt.get_params() == expected
    est.set_params(horizon=2, window=6)
    assert (est.horizon, est.window) == (2, 6) and copy.horizon == 3


def test_it_is_task_incremental_learning_with_the_prospective_strategy(gait):
    own = {"horizon": 2, "imagined_fraction": 0.3, "dynamics_epochs": 2}
    regressor = learn(prospective(**own), gait)
    params = {k: v for k, v in regressor.get_params().items() if k in BASE}
    explicit = learn(TaskIncrementalRegressor(strategy=Prospective(**own), **params), gait)
    assert type(regressor.strategy_) is Prospective
    assert regressor.strategy_.get_params() == explicit.strategy_.get_params()
    X, _, task, sequence = gait
    for label in regressor.tasks_:
        rows = task == label
        np.testing.assert_array_equal(
            regressor.predict(X[rows], task=label, sequence=sequence[rows]),
            explicit.predict(X[rows], task=label, sequence=sequence[rows]))


def test_test_parameters_add_the_strategy_budget():
    assert ProspectiveRehearsalRegressor._get_test_params() == {
        **TaskIncrementalRegressor._get_test_params(), **Prospective._get_test_params()}
    assert ProspectiveRehearsalRegressor._get_test_params("checks") == {
        **TaskIncrementalRegressor._get_test_params("checks"), **Prospective._get_test_params()}
