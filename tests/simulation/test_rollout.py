"""closed_loop: exact reproduction of the recording, batching, divergence, limits, errors."""

import numpy as np
import pandas as pd
import pytest

from skprospective.datasets import residual_limb
from skprospective.simulation import KinematicCoupling, closed_loop
from tests.helpers import incremental
from tests.simulation.helpers import HORIZON, arrays, oracle


def test_perfect_predictions_reproduce_the_recording(scenario):
    X, y = arrays(scenario)
    result = closed_loop(oracle(y), X, y, KinematicCoupling(scenario), sequence=scenario.sequence,
                         horizon=HORIZON, n_segments=25, random_state=0, window=8)
    steps = result.starts[:, None] + np.arange(HORIZON)
    np.testing.assert_array_equal(result.inputs, X[steps])  # bit for bit
    np.testing.assert_array_equal(result.predictions[..., 0], y[steps])
    assert result.r2 == result.open_loop_r2 == 1.0 and result.rmse == 0.0
    assert (result.divergence_steps == HORIZON).all()
    assert all(len(set(scenario.sequence[s])) == 1 for s in steps)  # inside one trial


def test_perfect_predictions_reproduce_resampled_recordings(opencap_coarse):
    bunch = residual_limb(opencap_coarse, sensors="onboard", resample_to=50)
    X, y = arrays(bunch)
    result = closed_loop(oracle(y), X, y, KinematicCoupling(bunch), sequence=bunch.sequence,
                         horizon=40, n_segments=30, random_state=1, window=4)
    np.testing.assert_array_equal(result.inputs, X[result.starts[:, None] + np.arange(40)])


def test_closed_loop_with_a_fitted_estimator_batches_and_matches_open_loop(opencap_coarse):
    bunch = residual_limb(opencap_coarse, sensors="onboard", resample_to=50)
    X, y = arrays(bunch)
    rows = np.isin(bunch.task, ["squat", "walking"])
    est = incremental(backbone_params={"channels": 8})
    for task in ("walking", "squat"):
        m = bunch.task == task
        est.partial_fit(X[m], y[m], task=task, sequence=bunch.sequence[m])
    coupling = KinematicCoupling(bunch)
    result = closed_loop(est, X[rows], y[rows], coupling, task=bunch.task[rows],
                         sequence=bunch.sequence[rows], horizon=30, n_segments=12,
                         random_state=0)
    task_of = bunch.task[rows][result.starts]
    assert set(task_of) == {"squat", "walking"}
    np.testing.assert_array_equal(result.predictions[:, 0], result.open_loop_predictions[:, 0])
    for task in ("walking", "squat"):
        pred = est.predict(X[rows], task=task, sequence=bunch.sequence[rows])
        steps = result.starts[task_of == task][:, None] + np.arange(30)
        np.testing.assert_allclose(result.open_loop_predictions[task_of == task, :, 0],
                                   pred[steps], atol=1e-4)
    assert result.inputs.shape == (12, 30, 5) and np.isfinite(result.r2)

    calls = []

    def counted(windows, index):
        calls.append(len(windows))
        return np.zeros((len(windows), 1))
    closed_loop(counted, X, y, coupling, sequence=bunch.sequence, horizon=30, n_segments=12,
                random_state=0, window=8)
    assert calls == [12 * 30] + [12] * 29  # one open-loop batch, then one call per step


def test_divergence_steps_and_summary(scenario):
    X, y = arrays(scenario)
    drift = lambda windows, index: (y[index] + 0.1 * (index % 1000))[:, None]  # noqa: E731
    result = closed_loop(drift, X, y, KinematicCoupling(scenario), sequence=scenario.sequence,
                         horizon=HORIZON, n_segments=8, random_state=0, window=8,
                         divergence_threshold=2.0)
    error = 0.1 * ((result.starts[:, None] + np.arange(HORIZON)) % 1000)
    expected = np.where((error > 2.0).any(1), np.argmax(error > 2.0, axis=1), HORIZON)
    np.testing.assert_array_equal(result.divergence_steps, expected)
    summary = result.summary()
    assert summary["horizon"] == HORIZON and summary["n_segments"] == 8
    assert summary["divergence_steps"] == pytest.approx(expected.mean())
    np.testing.assert_allclose(result.error_by_step, result.open_loop_error_by_step)


def test_bad_closed_loop_arguments(opencap_coarse):
    bunch = residual_limb(opencap_coarse, sensors="onboard")
    X, y = arrays(bunch)
    coupling = KinematicCoupling(bunch)
    with pytest.raises(ValueError, match="needs window"):
        closed_loop(oracle(y), X, y, coupling)
    with pytest.raises(ValueError, match="no trial holds"):
        closed_loop(oracle(y), X, y, coupling, sequence=bunch.sequence, horizon=5000, window=4)
    with pytest.raises(ValueError, match="input columns"):
        closed_loop(oracle(y), X[:, :3], y, coupling, window=4)
    with pytest.raises(ValueError, match="columns differ"):
        closed_loop(oracle(y), pd.DataFrame(X[:, ::-1], columns=bunch.feature_names[::-1]), y,
                    coupling, window=4)
    with pytest.raises(TypeError, match="next_sample"):
        closed_loop(oracle(y), X, y, object(), window=4)
    with pytest.raises(ValueError, match="device-side sensors"):
        KinematicCoupling(residual_limb(opencap_coarse))


def test_command_limits_clamp_what_the_device_executes(opencap_coarse):
    bunch = residual_limb(opencap_coarse, sensors="onboard")
    X, y = arrays(bunch)
    coupling = KinematicCoupling(bunch)
    wild = oracle(y, 100.0)
    free = closed_loop(wild, X, y, coupling, sequence=bunch.sequence, horizon=20, n_segments=5,
                       random_state=0, window=4)
    held = closed_loop(wild, X, y, coupling, sequence=bunch.sequence, horizon=20, n_segments=5,
                       random_state=0, window=4, command_limits=(-30.0, 30.0))
    assert free.predictions.max() > 100 and held.predictions.max() == 30.0
    encoder = bunch.feature_names.index("encoder_ankle_angle_r")
    assert np.isclose(held.inputs[:, 1:, encoder].max(), 30.0)
    assert held.open_loop_predictions.max() == 30.0
    with pytest.raises(ValueError, match="lower <= upper"):
        closed_loop(wild, X, y, coupling, window=4, command_limits=(1.0, -1.0))
