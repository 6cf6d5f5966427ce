"""scikit-learn's estimator checks, with only documented expected failures: CausalWindows,
both estimators, every strategy (as an object) and every backbone, and the seed ensemble,
at the "checks" budget."""

import pytest
from sklearn.utils.estimator_checks import check_regressors_train, parametrize_with_checks

from skprospective import (
    ProspectiveRehearsalRegressor,
    SeedEnsembleRegressor,
    TaskIncrementalRegressor,
)
from skprospective.nn import BACKBONES
from skprospective.preprocessing import CausalWindows
from skprospective.strategies import STRATEGIES, Strategy

CHECKS = TaskIncrementalRegressor._get_test_params("checks")

# A causal model's prediction for a sample depends on the samples before it, so
# predicting a subset, or the same samples in another order, changes the
# windows and hence the predictions. That is the point of the estimator.
CAUSAL_FAILURES = {
    "check_methods_subset_invariance": "a sample's window depends on the samples before it",
    "check_methods_sample_order_invariance": "a sample's window depends on sample order",
}
ESTIMATOR_FAILURES = {
    **CAUSAL_FAILURES,
    # A couple of epochs on 2-4 random features cannot reach the check's R² > 0.5;
    # the estimator's accuracy is tested on real gait data instead.
    "check_regressors_train": "few epochs (fast test parameters) on random data",
}

#: About the same small size for every non-default backbone, to keep the checks fast.
SMALL_BACKBONES = {
    "lstm": {"hidden_size": 8},
    "transformer": {"d_model": 8, "nhead": 2, "dim_feedforward": 16},
    "mlp": {"hidden": 16, "out_features": 8},
    "linear": {"out_features": 8},
}

ESTIMATORS = [
    CausalWindows(window=3),
    *(TaskIncrementalRegressor(strategy=cls(**cls._get_test_params()), **CHECKS)
      for cls in STRATEGIES.values()),
    *(TaskIncrementalRegressor(backbone=name, backbone_params=SMALL_BACKBONES[name], **CHECKS)
      for name in BACKBONES if name != "tcn"),  # the TCN (default) is in every line above
    ProspectiveRehearsalRegressor(**ProspectiveRehearsalRegressor._get_test_params("checks")),
    SeedEnsembleRegressor(TaskIncrementalRegressor(**CHECKS), n_members=2, random_state=0),
]


def expected_failed_checks(estimator):
    return CAUSAL_FAILURES if isinstance(estimator, CausalWindows) else ESTIMATOR_FAILURES


def test_every_strategy_and_backbone_is_checked():
    strategies = {type(e.strategy) for e in ESTIMATORS
                  if isinstance(getattr(e, "strategy", None), Strategy)}
    assert strategies == set(STRATEGIES.values())
    assert {e.backbone for e in ESTIMATORS if hasattr(e, "backbone")} == set(BACKBONES)
    assert SMALL_BACKBONES.keys() == set(BACKBONES) - {"tcn"}


@parametrize_with_checks(ESTIMATORS, expected_failed_checks=expected_failed_checks)
def test_sklearn_compatible(estimator, check):
    check(estimator)


REAL_BUDGET = {"window": 1, "max_epochs": 10, "min_steps": 0, "batch_size": 32,
               "random_state": 0}


@pytest.mark.parametrize("name", ["replay", "ewc", "si", "gem", "pnn", "noise"])
def test_regressors_train_passes_with_a_real_budget(name):
    """The expected failure above is the fast budget, not the strategy."""
    check_regressors_train(
        "TaskIncrementalRegressor",
        TaskIncrementalRegressor(strategy=STRATEGIES[name](), **REAL_BUDGET),
    )


@pytest.mark.parametrize("backbone", sorted(SMALL_BACKBONES))
def test_regressors_train_passes_with_a_real_budget_for_every_backbone(backbone):
    check_regressors_train(
        "TaskIncrementalRegressor", TaskIncrementalRegressor(backbone=backbone, **REAL_BUDGET))
