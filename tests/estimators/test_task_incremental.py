"""TaskIncrementalRegressor's own parameters: ``strategy`` (an object or a short name) and the
deprecated ``strategy_params``."""

import inspect

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.utils._param_validation import InvalidParameterError

from skprospective import TaskIncrementalRegressor
from skprospective.strategies import EWC, GEM, PNN, SI, STRATEGIES, GaussianNoiseRehearsal
from tests.helpers import fast_strategy, incremental, learn, task_parts

DEFAULTS = {
    "ewc": {"ewc_lambda": 2.0, "decay": 1.0, "fisher_samples": None, "fisher_batch_size": 256},
    "si": {"si_lambda": 1.0, "xi": 0.1},
    "gem": {"memory_strength": 0.5, "memory_batch_size": 100},
    "pnn": {"lateral": "auto"},
    "noise": {"scale": 0.1, "noisy_fraction": 0.5, "where": "newest", "budget": "extra"},
}
CHANGED = {"ewc": {"ewc_lambda": 7.0}, "si": {"xi": 0.3}, "gem": {"memory_strength": 0.0},
           "pnn": {"lateral": "features"}, "noise": {"scale": 0.25}}
CLASSES = {"ewc": EWC, "si": SI, "gem": GEM, "pnn": PNN, "noise": GaussianNoiseRehearsal}


def _one_task(gait):
    X, y, s = next(iter(task_parts(gait).values()))
    return X, y, s


@pytest.mark.parametrize("name", sorted(STRATEGIES))
def test_a_strategy_name_is_the_class_with_its_defaults(gait, name):
    X, y, s = _one_task(gait)
    est = incremental(strategy=name, max_epochs=1).partial_fit(X, y, sequence=s)
    assert est.strategy == name
    assert type(est.strategy_) is STRATEGIES[name]
    assert est.strategy_.get_params() == STRATEGIES[name]().get_params()


@pytest.mark.parametrize("name", sorted(CHANGED))
def test_hyper_parameters_go_through_the_strategy_object(gait, name):
    cls = CLASSES[name]
    assert cls().get_params() == DEFAULTS[name]
    est = clone(incremental(strategy=cls(), max_epochs=1)).set_params(
        **{f"strategy__{k}": v for k, v in CHANGED[name].items()})
    for key, value in CHANGED[name].items():
        assert est.get_params()[f"strategy__{key}"] == value
    learn(est, gait, n_tasks=1)
    assert est.strategy_.get_params() == {**DEFAULTS[name], **CHANGED[name]}
    with pytest.raises(ValueError, match="no_such"):
        clone(est).set_params(strategy__no_such=1)


def test_strategy_params_still_works_and_warns_naming_the_replacement(gait):
    """The deprecated spelling: a name plus strategy_params (removed in 0.3)."""
    X, y, s = _one_task(gait)
    old = incremental(strategy="ewc", strategy_params={"ewc_lambda": 7.0, "decay": 0.5})
    with pytest.warns(FutureWarning, match=r"strategy_params is deprecated.*strategy=EWC\("):
        old.partial_fit(X, y, sequence=s)
    assert type(old.strategy_) is EWC
    assert old.strategy_.get_params() == {**DEFAULTS["ewc"], "ewc_lambda": 7.0, "decay": 0.5}
    new = incremental(strategy=EWC(ewc_lambda=7.0, decay=0.5)).partial_fit(X, y, sequence=s)
    np.testing.assert_array_equal(old.predict(X, sequence=s), new.predict(X, sequence=s))
    # A wrong key of the old spelling is still a clear error.
    with pytest.warns(FutureWarning), pytest.raises(ValueError, match="Invalid strategy_params"):
        incremental(strategy="prospective", strategy_params={"nope": 1}).fit(X, y)


def test_strategy_params_with_a_strategy_object_is_refused(gait):
    X, y, _ = _one_task(gait)
    est = incremental(strategy=EWC(), strategy_params={"ewc_lambda": 7.0})
    with pytest.raises(ValueError, match="strategy_params only applies to a strategy given by name"):
        est.fit(X, y)
    assert not hasattr(est, "module_")


def test_unknown_strategy_names_and_types_are_refused(gait):
    X, y, _ = _one_task(gait)
    with pytest.raises(InvalidParameterError, match="strategy"):
        incremental(strategy="magic").fit(X, y)
    with pytest.raises(InvalidParameterError, match="strategy"):
        incremental(strategy=EWC).fit(X, y)  # the class, not an object


def test_the_estimator_fits_a_clone_of_its_strategy(gait):
    strategy = EWC(ewc_lambda=10.0)
    est = learn(incremental(strategy=strategy), gait, n_tasks=2)
    assert est.strategy is strategy
    assert est.strategy_ is not strategy and type(est.strategy_) is EWC
    assert not hasattr(strategy, "fisher_") and est.strategy_.fisher_
    # set_params on the configured object reaches the next fit, not the fitted clone.
    est.set_params(strategy__ewc_lambda=3.0)
    assert strategy.ewc_lambda == 3.0 and est.strategy_.ewc_lambda == 10.0


def test_no_rehearsal_strategy_keeps_no_buffer(gait):
    est = learn(incremental(strategy="none"), gait)
    assert est.buffer_ is None and est.rehearsal_samples_ == {}


def test_signature_lists_the_strategy_then_every_shared_parameter():
    from skprospective.estimators._base import _BaseTaskIncremental

    signature = inspect.signature(TaskIncrementalRegressor)
    base = [n for n in inspect.signature(_BaseTaskIncremental.__init__).parameters if n != "self"]
    assert list(signature.parameters) == ["strategy", "strategy_params", *base]
    for name in base:
        assert signature.parameters[name].kind is inspect.Parameter.KEYWORD_ONLY
    assert set(TaskIncrementalRegressor().get_params(deep=False)) == {
        "strategy", "strategy_params", *base}
    # The signature is what the constructor accepts.
    assert TaskIncrementalRegressor("ewc").strategy == "ewc"
    with pytest.raises(TypeError):
        TaskIncrementalRegressor("ewc", None, "tcn")  # the shared ones are keyword-only


def test_fast_strategies_are_the_classes_test_parameters():
    for name, cls in STRATEGIES.items():
        obj = fast_strategy(name)
        assert type(obj) is cls
        assert obj.get_params() == {**cls().get_params(), **cls._get_test_params()}
