"""MismatchedPlant: it changes the device channels exactly as specified, and nothing else."""

import numpy as np
import pytest

from skprospective.simulation import KinematicCoupling, MismatchedPlant

from .helpers import arrays


@pytest.fixture
def onboard(scenario):
    return scenario


def _step(plant, X, deviations, k=100):
    return plant.next_sample(X[k - 1:k], None, X[k:k + 1], deviations, [k])[0] - X[k]


def test_nominal_settings_are_the_kinematic_plant(scenario):
    X, y = arrays(scenario)
    plant, nominal = MismatchedPlant(scenario), KinematicCoupling(scenario)
    rng = np.random.default_rng(0)
    d = rng.normal(size=(1, plant.memory, 1))
    np.testing.assert_allclose(_step(plant, X, d), _step(nominal, X, d[:, -nominal.memory:]))


def test_offset_and_bias_touch_only_the_device_channels(scenario):
    X, y = arrays(scenario)
    names = scenario.feature_names
    zero = np.zeros((1, MismatchedPlant(scenario).memory, 1))
    moved = _step(MismatchedPlant(scenario, offset=2.0, bias=0.5), X, zero)
    plant = MismatchedPlant(scenario)
    for j, name in enumerate(names):
        if j in plant.angle_channels:
            expected = 2.5
        elif j in plant.device_channels:
            expected = 0.5
        else:
            expected = 0.0
        assert moved[j] == pytest.approx(expected), name
    assert "device_foot_angle_r" in [names[j] for j in plant.angle_channels]
    assert not any(names[j].startswith("socket") for j in plant.device_channels)


def test_gain_scales_the_response_to_a_deviation(scenario):
    X, y = arrays(scenario)
    d = np.zeros((1, MismatchedPlant(scenario).memory, 1))
    d[0, -1] = 3.0
    nominal = _step(MismatchedPlant(scenario), X, d)
    scaled = _step(MismatchedPlant(scenario, gain=0.5), X, d)
    np.testing.assert_allclose(scaled, 0.5 * nominal, atol=1e-9)


def test_delay_shifts_the_response_by_whole_samples(scenario):
    X, y = arrays(scenario)
    plant = MismatchedPlant(scenario, delay=2)
    d = np.zeros((1, plant.memory, 1))
    d[0, -1] = 3.0  # the newest command: not felt yet, it arrives two samples later
    assert np.allclose(_step(plant, X, d), 0.0)
    d = np.zeros((1, plant.memory, 1))
    d[0, -3] = 3.0  # the command of two samples ago is what the joint does now
    undelayed = np.zeros((1, plant.memory, 1))
    undelayed[0, -1] = 3.0
    np.testing.assert_allclose(_step(plant, X, d), _step(MismatchedPlant(scenario), X,
                                                         undelayed), atol=1e-9)


def test_lag_is_a_first_order_response(scenario):
    plant = MismatchedPlant(scenario, lag=0.05)
    step = np.zeros((1, plant.memory, 1))
    step[0, :, 0] = 1.0  # a constant deviation held over the whole memory
    actuated = plant.actuated(step)[0, :, 0]
    alpha = (1 / scenario.device.sampling_rate) / (0.05 + 1 / scenario.device.sampling_rate)
    expected = 1.0 - (1.0 - alpha) ** np.arange(1, plant.memory + 1)
    np.testing.assert_allclose(actuated, expected)
    assert actuated[-1] > 0.98  # the memory holds the lag's tail


def test_noise_is_seeded_and_only_on_device_channels(scenario):
    X, y = arrays(scenario)
    zero = np.zeros((1, MismatchedPlant(scenario).memory, 1))
    a = _step(MismatchedPlant(scenario, noise=1.0, random_state=3), X, zero)
    b = _step(MismatchedPlant(scenario, noise=1.0, random_state=3), X, zero)
    np.testing.assert_array_equal(a, b)
    plant = MismatchedPlant(scenario)
    other = np.setdiff1d(np.arange(len(a)), plant.device_channels)
    assert np.all(a[other] == 0.0) and np.all(a[plant.device_channels] != 0.0)


def test_invalid_settings_are_refused(scenario):
    with pytest.raises(ValueError, match=">= 0"):
        MismatchedPlant(scenario, delay=-1)
    with pytest.raises(ValueError, match=">= 0"):
        MismatchedPlant(scenario, lag=-0.1)
