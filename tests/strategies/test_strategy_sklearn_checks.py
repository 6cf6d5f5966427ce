"""scikit-learn's estimator checks for every strategy and backbone, with the core's expected failures."""

import pytest
from sklearn.utils.estimator_checks import parametrize_with_checks

from skprospective import TaskIncrementalRegressor

FAST = dict(window=3, max_epochs=2, batch_size=32, random_state=0)

# The same documented expected failures as the core estimators
# (tests/estimators/test_sklearn_compat.py), copied so this file stands alone.
EXPECTED_FAILURES = {
    "check_methods_subset_invariance": "a sample's window depends on the samples before it",
    "check_methods_sample_order_invariance": "a sample's window depends on sample order",
    "check_regressors_train": "few epochs (fast test parameters) on random data",
}

#: The core test checks the default strategy (replay) and prospective on the TCN; here
#: every other strategy, and every other backbone (small, to keep the checks fast).
OTHER_STRATEGIES = ("none", "ewc", "si", "gem", "pnn", "noise", "matched_noise")
OTHER_BACKBONES = {
    "lstm": {"hidden_size": 8},
    "transformer": {"d_model": 8, "nhead": 2, "dim_feedforward": 16},
    "mlp": {"hidden": 16, "out_features": 8},
    "linear": {"out_features": 8},
}
ESTIMATORS = [
    TaskIncrementalRegressor(strategy=name, **FAST) for name in OTHER_STRATEGIES
] + [
    TaskIncrementalRegressor(backbone=name, backbone_params=params, **FAST)
    for name, params in OTHER_BACKBONES.items()
]


@parametrize_with_checks(ESTIMATORS, expected_failed_checks=lambda est: EXPECTED_FAILURES)
def test_sklearn_compatible(estimator, check):
    check(estimator)


@pytest.mark.parametrize("strategy", ["ewc", "si", "gem", "pnn", "noise"])
def test_regressors_train_passes_with_a_real_budget(strategy):
    """The expected failure above is the fast budget, not the strategy."""
    from sklearn.utils.estimator_checks import check_regressors_train

    check_regressors_train(
        "TaskIncrementalRegressor",
        TaskIncrementalRegressor(strategy=strategy, window=1, max_epochs=10, batch_size=32,
                                 random_state=0),
    )


@pytest.mark.parametrize("backbone", sorted(OTHER_BACKBONES))
def test_regressors_train_passes_with_a_real_budget_for_every_backbone(backbone):
    from sklearn.utils.estimator_checks import check_regressors_train

    check_regressors_train(
        "TaskIncrementalRegressor",
        TaskIncrementalRegressor(backbone=backbone, window=1, max_epochs=10, batch_size=32,
                                 random_state=0),
    )
