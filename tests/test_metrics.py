"""Metrics by hand: R², RMSE, NRMSE, backward transfer and the forgetting ratio."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from sklearn.metrics import r2_score

from skprospective.metrics import backward_transfer, forgetting_ratio, nrmse, r2, rmse

# errors[i, j]: error on task j after stage i (3 tasks)
E = np.array([
    [0.10, 0.80, 0.90],
    [0.30, 0.20, 0.70],
    [0.40, 0.25, 0.05],
])


def test_backward_transfer_by_hand():
    # BWT(t) = 1/(t-1) Σ_{j<t} [ε_j(j) − ε_t(j)]
    bwt2 = (0.10 - 0.30) / 1
    bwt3 = ((0.10 - 0.40) + (0.20 - 0.25)) / 2
    np.testing.assert_allclose(backward_transfer(E), [bwt2, bwt3])


def test_forgetting_ratio_by_hand():
    # FR(t) = (ε_T(t) − ε_t(t)) / ε_t(t), t = 1..T-1
    np.testing.assert_allclose(forgetting_ratio(E), [(0.40 - 0.10) / 0.10,
                                                     (0.25 - 0.20) / 0.20])


def test_forgetting_and_transfer_need_a_square_matrix():
    with pytest.raises(ValueError):
        backward_transfer(np.zeros((2, 3)))
    with pytest.raises(ValueError):
        forgetting_ratio(np.zeros((2, 3)))


@settings(max_examples=50, deadline=None)
@given(y=arrays(np.float64, st.tuples(st.integers(2, 30), st.integers(1, 3)),
                elements=st.floats(-100, 100)),
       noise=st.floats(0.0, 10.0), seed=st.integers(0, 2**16))
def test_errors_by_hand(y, noise, seed):
    y_pred = y + noise * np.random.default_rng(seed).normal(size=y.shape)
    expected_rmse = np.sqrt(np.mean((y - y_pred) ** 2))
    assert rmse(y, y_pred) == pytest.approx(expected_rmse, rel=1e-9, abs=1e-12)
    span = np.ptp(y, axis=0)
    per_output = np.sqrt(np.mean((y - y_pred) ** 2, axis=0))
    if (span > 0).any():
        expected = np.mean(per_output[span > 0] / span[span > 0])
        assert nrmse(y, y_pred) == pytest.approx(expected, rel=1e-9, abs=1e-12)
    if (y.std(axis=0) > 1e-6).all():
        assert r2(y, y_pred) == pytest.approx(r2_score(y, y_pred), rel=1e-9, abs=1e-12)
