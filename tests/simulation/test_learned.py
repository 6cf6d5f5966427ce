"""StructuredCoupling: the command pathway learned from recordings, against known Jacobians."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.exceptions import NotFittedError

from skprospective.evaluation._closed_loop import device_channels
from skprospective.simulation import KinematicCoupling, StructuredCoupling, angle_sensitivity

from .helpers import arrays


def synthetic_plant(gains, n=3000, seed=0):
    """A body random walk, an angle mostly explained by it, and a device channel
    ``dev[k+1] = body0[k+1] + sum_l gains[l] * y[k-l]`` (the known Jacobian)."""
    rng = np.random.default_rng(seed)
    body = np.cumsum(rng.normal(size=(n, 2)), axis=0)
    y = body @ [0.8, -0.3] + 0.2 * rng.normal(size=n)
    dev = body[:, 0].copy()
    for lag, g in enumerate(gains):
        dev[1 + lag:] += g * y[: n - 1 - lag]
    return np.c_[body, dev], y


@settings(max_examples=10, deadline=None)
@given(st.lists(st.floats(-2.0, 2.0), min_size=1, max_size=3))
def test_recovers_a_known_jacobian(gains):
    X, y = synthetic_plant(gains)
    coupling = StructuredCoupling([2], command_lags=len(gains) + 1).fit(X, y)
    recovered = coupling.gain_[0, :, 0]
    np.testing.assert_allclose(recovered[: len(gains)], gains, atol=0.02)
    assert abs(recovered[-1]) < 0.02  # the extra lag the plant does not have


def test_response_to_a_command_follows_the_learned_gains():
    X, y = synthetic_plant([1.0, 0.5])
    coupling = StructuredCoupling([2], command_lags=2).fit(X, y)
    deviations = np.zeros((1, 2, 1))
    deviations[0, -1] = 4.0  # newest command 4 above the recording
    deviations[0, -2] = -2.0  # the one before, 2 below
    moved = coupling.next_sample(X[9:10], None, X[10:11], deviations) - X[10]
    expected = 4.0 * coupling.gain_[0, 0, 0] - 2.0 * coupling.gain_[0, 1, 0]
    np.testing.assert_allclose(moved[0], [0.0, 0.0, expected], atol=1e-12)
    # No deviation: the recording comes back exactly.
    assert np.array_equal(coupling.next_sample(X[9:10], None, X[10:11], np.zeros((1, 2, 1))),
                          X[10:11])


@pytest.mark.parametrize("sensors", ["onboard", "full"])
def test_learns_the_device_kinematics_from_the_recording(opencap_coarse, sensors):
    """On the real OpenCap data the kinematic plant's Jacobian is known: +1 degree of
    command moves the encoder and the prosthetic foot angle by +1 degree one sample later.
    The coupling learned from the first task's recording finds it, where the paper's MLP
    g found -0.008 (the angle is predictable from the body, R² 0.997)."""
    from skprospective.datasets import residual_limb

    gait = residual_limb(opencap_coarse, device_sensors=True, sensors=sensors)
    X, y = arrays(gait)
    rows = gait.task == gait.task_names[0]
    coupling = StructuredCoupling(device_channels(gait)).fit(gait.data[rows], y[rows],
                                                            gait.sequence[rows])
    names = list(gait.feature_names)
    angles = ["device_foot_angle_r"] + (["encoder_ankle_angle_r"] if sensors == "onboard" else [])
    for channel in angles:
        i = list(coupling.device_index_).index(names.index(channel))
        assert coupling.gain_[i, 0, 0] == pytest.approx(1.0, abs=0.01), channel
        np.testing.assert_allclose(coupling.gain_[i, 1:, 0], 0.0, atol=0.01)
    # The velocity channel's response is the Savitzky-Golay filter's weights.
    kinematic = KinematicCoupling(gait)
    v = names.index("device_foot_angle_r_vel")
    i = list(coupling.device_index_).index(v)
    steady = kinematic.device.coefficients[-1] * kinematic.device.velocity_gain[v, 0]
    np.testing.assert_allclose(coupling.gain_[i, : len(steady), 0], steady,
                               atol=0.01 * np.abs(steady).max())
    # And the sensitivity diagnostic sees that it responds to the angle.
    assert not angle_sensitivity(
        lambda x, c: coupling.next_sample(x, c, X[1:501], _newest(c - y[:500, None])),
        X[:500], y[:500, None], X[1:501]).ignores_angle


def _newest(deviation):
    return deviation[:, None, :]


def test_names_and_errors():
    X, y = synthetic_plant([1.0])
    with pytest.raises(NotFittedError, match="fit"):
        StructuredCoupling([2]).next_sample(X[:1], None, X[1:2], np.zeros((1, 1, 1)))
    with pytest.raises(ValueError, match="not a column"):
        StructuredCoupling(["encoder"]).fit(X, y)
    with pytest.raises(ValueError, match="out of range"):
        StructuredCoupling([7]).fit(X, y)
    with pytest.raises(ValueError, match="too few transitions"):
        StructuredCoupling([2]).fit(X[:10], y[:10])
    with pytest.raises(ValueError, match="empty"):
        StructuredCoupling([]).fit(X, y)
