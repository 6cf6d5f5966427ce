"""Couplings: KinematicCoupling moves exactly the device channels as residual_limb would, and
LearnedCoupling wraps torch modules, regressors and callables."""

import numpy as np
import pytest
import torch
from sklearn.linear_model import Ridge
from sklearn.utils import Bunch

from skprospective.datasets import residual_limb
from skprospective.nn import DynamicsModel
from skprospective.simulation import KinematicCoupling, LearnedCoupling, closed_loop
from tests.simulation.helpers import HORIZON, arrays, oracle


def test_constant_offset_moves_exactly_the_device_channels(scenario):
    X, y = arrays(scenario)
    coupling = KinematicCoupling(scenario)
    result = closed_loop(oracle(y, 5.0), X, y, coupling, sequence=scenario.sequence,
                         horizon=HORIZON, n_segments=10, random_state=0, window=8)
    shift = result.inputs - X[result.starts[:, None] + np.arange(HORIZON)]
    names = scenario.feature_names
    device = scenario.device
    assert not shift[:, 0].any()  # step 0 is recorded
    for j, name in enumerate(names):
        if name.startswith("device_") and not name.endswith("_vel") or name.startswith("encoder_"):
            np.testing.assert_allclose(shift[:, 1:, j], 5.0, atol=1e-9)
        elif name.endswith("_vel") and name.startswith("device_"):
            # The causal Savitzky-Golay slope of a 5-degree step: a transient, then zero.
            weights = device.coefficients[-1]
            expected = 5.0 * np.cumsum(weights)[:HORIZON - 1]
            expected = np.r_[expected, np.zeros(HORIZON - 1 - len(expected))]
            np.testing.assert_allclose(shift[:, 1:, j], np.broadcast_to(expected, shift[:, 1:, j].shape),
                                       atol=1e-6)
            assert abs(shift[0, 1, j]) > 10 and np.allclose(shift[:, coupling.memory + 1:, j], 0)
        else:
            assert not shift[:, :, j].any(), name  # residual body follows the recording


def test_closed_loop_matches_residual_limb_on_the_commanded_recording(opencap_coarse):
    """Any predictor: the rollout's inputs are residual_limb of the recording whose angle is
    replaced by the commands (the coupling and the dataset agree on the kinematics)."""
    bunch = residual_limb(opencap_coarse, sensors="onboard")
    X, y = arrays(bunch)
    rng = np.random.default_rng(3)
    noise = rng.normal(scale=4.0, size=len(y))
    noisy = lambda windows, index: (y[index] + noise[index])[:, None]  # noqa: E731
    result = closed_loop(noisy, X, y, KinematicCoupling(bunch), sequence=bunch.sequence,
                         horizon=HORIZON, n_segments=3, random_state=2, window=8)
    for i, s in enumerate(result.starts):
        commanded = opencap_coarse.target.copy()
        commanded.iloc[s:s + HORIZON - 1] += noise[s:s + HORIZON - 1]
        counterfactual = residual_limb(Bunch(**{**opencap_coarse, "target": commanded}), sensors="onboard")
        np.testing.assert_allclose(result.inputs[i],
                                   counterfactual.data.to_numpy()[s:s + HORIZON], atol=1e-9)


def test_segments_near_a_trial_start_use_the_warm_up_filter(opencap_coarse):
    bunch = residual_limb(opencap_coarse, sensors="onboard")
    X, y = arrays(bunch)
    rows = np.flatnonzero(bunch.sequence == "walking2")[:100]
    Xs, ys = X[rows], y[rows]
    result = closed_loop(oracle(ys, 2.0), Xs, ys, KinematicCoupling(bunch),
                         sequence=bunch.sequence[rows], horizon=90, n_segments=11,
                         random_state=0, window=8)
    assert result.starts.min() < 5
    for i, s in enumerate(result.starts):
        if s == 0:  # a trial's first sample holds its own angle: no command reaches it
            continue
        commanded = opencap_coarse.target.copy()
        commanded.iloc[rows[s:s + 89]] += 2.0
        counterfactual = residual_limb(Bunch(**{**opencap_coarse, "target": commanded}), sensors="onboard")
        np.testing.assert_allclose(result.inputs[i], counterfactual.data.to_numpy()[rows][s:s + 90],
                                   atol=1e-9)


def test_learned_coupling_accepts_torch_modules_regressors_and_callables():
    torch.manual_seed(0)
    g = DynamicsModel(3, 1)
    x, c = np.random.default_rng(0).normal(size=(7, 3)), np.ones((7, 1))
    with torch.no_grad():
        expected = g(torch.as_tensor(x, dtype=torch.float32), torch.ones(7, 1)).numpy()
    np.testing.assert_allclose(LearnedCoupling(g).next_sample(x, c, None, None), expected,
                               rtol=1e-6)
    ridge = Ridge().fit(np.c_[x, c], x)
    np.testing.assert_allclose(LearnedCoupling(ridge).predict(x, c), ridge.predict(np.c_[x, c]))
    np.testing.assert_array_equal(LearnedCoupling(lambda a, b: a + b).predict(x, c), x + 1)
    with pytest.raises(TypeError, match="torch module"):
        LearnedCoupling(3).predict(x, c)
