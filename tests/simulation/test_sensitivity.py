"""angle_sensitivity: does a one-step model respond to the joint angle it is given?"""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.linear_model import Ridge

from skprospective.datasets import residual_limb
from skprospective.simulation import (
    DynamicsSensitivity,
    LearnedCoupling,
    angle_sensitivity,
    closed_loop,
    dynamics_transitions,
)
from tests.simulation.helpers import arrays, oracle


def test_learned_coupling_flags_a_model_that_ignores_the_angle(opencap_coarse):
    bunch = residual_limb(opencap_coarse, sensors="onboard")
    X, y = arrays(bunch)
    inputs, targets = dynamics_transitions(X, y, bunch.sequence)
    uses = LearnedCoupling(Ridge(alpha=1e-3).fit(inputs, targets))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sensitivity = uses.sensitivity(X, y, bunch.sequence)
    assert not sensitivity.ignores_angle and sensitivity.max_share > 0.5
    assert bunch.feature_names[sensitivity.most_responsive].startswith(("encoder", "device"))
    blind_model = Ridge(alpha=1e-3).fit(inputs[:, :-1], targets)  # never sees the angle
    blind = LearnedCoupling(lambda x, y: blind_model.predict(x))
    with pytest.warns(UserWarning, match="barely responds to the joint-angle input"):
        result = closed_loop(oracle(y), X, y, blind, sequence=bunch.sequence, horizon=20,
                             n_segments=5, random_state=0, window=8)
    assert result.coupling_sensitivity.ignores_angle
    assert blind.sensitivity_.max_share < 0.05


def _transitions(n=400, n_features=4, seed=0):
    rng = np.random.default_rng(seed)
    x, y = rng.normal(size=(n, n_features)), rng.normal(size=(n, 1))
    return x, y


@settings(max_examples=40, deadline=None)
@given(feature=st.integers(0, 3), coefficient=st.floats(0.2, 5.0), seed=st.integers(0, 2**16))
def test_a_model_driven_by_the_angle_is_found_on_its_feature(feature, coefficient, seed):
    x, y = _transitions(seed=seed)
    direction = np.eye(4)[feature]

    def predict(x, y):
        return 0.9 * x + coefficient * y * direction

    x_next = predict(x, y)
    result = angle_sensitivity(predict, x, y, x_next)
    assert not result.ignores_angle
    assert result.most_responsive == feature and result.max_share == pytest.approx(1.0)
    assert result.error == 0.0 and result.error_permuted > 0
    # gain: RMS over features of the response per sd of angle change, in feature sds.
    expected = coefficient * y.std() / x_next[:, feature].std() / np.sqrt(4)
    assert result.gain == pytest.approx(expected, rel=1e-6)
    assert result.n_samples == len(x)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**16))
def test_a_model_that_ignores_the_angle_is_flagged(seed):
    x, y = _transitions(seed=seed)
    x_next = 0.9 * x + 0.3 * y  # the recording depends on the angle, the model does not
    result = angle_sensitivity(lambda x, y: 0.9 * x, x, y, x_next)
    assert result.ignores_angle and result.max_share == 0.0 and result.gain == 0.0
    assert result.share == 0.0


def test_tolerance_decides_ignores_angle():
    x, y = _transitions()
    x_next = x + 1.0 * y * np.eye(4)[0]

    def weak(x, y):
        return x + 0.2 * y * np.eye(4)[0]  # responds a little, in the right direction

    result = angle_sensitivity(weak, x, y, x_next, tolerance=0.05)
    assert 0.05 < result.max_share < 0.9 and not result.ignores_angle
    strict = angle_sensitivity(weak, x, y, x_next, tolerance=result.max_share + 1e-6)
    assert strict.ignores_angle and strict.tolerance == pytest.approx(result.max_share + 1e-6)


def test_sensitivity_is_a_plain_record():
    x, y = _transitions()
    result = angle_sensitivity(lambda x, y: x + y, x, y, x + y)
    assert DynamicsSensitivity(**result.to_dict()) == result
    assert all(isinstance(v, (bool, int, float)) for v in result.to_dict().values())
