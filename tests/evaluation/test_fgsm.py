"""FGSM: the adversarial attack of the robustness experiments, on linear and deep models."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.base import BaseEstimator, RegressorMixin, clone
from sklearn.linear_model import Ridge
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from skprospective.evaluation import FGSM
from skprospective.evaluation._fgsm import _resolve_window
from skprospective.preprocessing import CausalWindows, causal_window_indices
from tests.helpers import incremental


def _sine_data(n=600, seed=0):
    rng = np.random.RandomState(seed)
    t = np.arange(n) / 100
    X = np.c_[np.sin(2 * np.pi * t), np.cos(2 * np.pi * 0.7 * t), 0.3 * rng.normal(size=n)]
    y = np.sin(2 * np.pi * t + 0.4) + 0.5 * np.cos(2 * np.pi * 0.7 * t)
    return X, y


@pytest.fixture(scope="module")
def ridge_pipeline():
    X, y = _sine_data()
    return make_pipeline(CausalWindows(window=6), StandardScaler(), Ridge(alpha=1.0)).fit(X, y), X, y


def _sse(model, X, y, **kw):
    return float(((model.predict(X, **kw) - y) ** 2).sum())


def _analytic_ridge_gradient(model, X, y):
    """d SSE / d raw sample of CausalWindows -> StandardScaler -> Ridge, by hand."""
    window = model[0].window
    n, d = X.shape
    w = (model[-1].coef_ / model[1].scale_).reshape(window, d)  # [lag position, feature]
    residual = model.predict(X) - y
    grad = np.zeros_like(X)
    idx = causal_window_indices(n, window)
    for pos in range(window):  # padding repeats a sample, so use add.at
        np.add.at(grad, idx[:, pos], 2.0 * residual[:, None] * w[pos])
    return grad


def test_finite_difference_gradient_is_exact_for_a_linear_pipeline(ridge_pipeline):
    model, X, y = ridge_pipeline
    grad = FGSM(model).gradient(X, y)
    np.testing.assert_allclose(grad, _analytic_ridge_gradient(model, X, y), rtol=1e-5, atol=1e-6)


def test_wrong_window_breaks_the_finite_difference_gradient(ridge_pipeline):
    # The fallback relies on the receptive field; a too-small one must be detectably wrong.
    model, X, y = ridge_pipeline
    grad = FGSM(model, window=2).gradient(X, y)
    assert not np.allclose(grad, _analytic_ridge_gradient(model, X, y), atol=1e-3)


def test_fgsm_beats_random_signs_on_a_linear_pipeline(ridge_pipeline):
    model, X, y = ridge_pipeline
    tau = 0.1
    X_adv = FGSM(model, tau=tau).perturb(X, y)
    rng = np.random.RandomState(0)
    random_losses = [
        _sse(model, X + tau * X.std(axis=0) * rng.choice([-1.0, 1.0], size=X.shape), y)
        for _ in range(20)
    ]
    assert _sse(model, X_adv, y) > 1.5 * max(random_losses)
    assert min(random_losses) > _sse(model, X, y)  # perturbations hurt at all


@settings(max_examples=20, deadline=None)
@given(tau=st.floats(0.01, 1.0), scale=st.sampled_from(["std", "raw"]))
def test_fgsm_step_size_and_tau_zero_identity(ridge_pipeline, tau, scale):
    model, X, y = ridge_pipeline
    X_adv = FGSM(model, tau=tau, scale=scale).perturb(X, y)
    unit = X.std(axis=0) if scale == "std" else np.ones(X.shape[1])
    np.testing.assert_allclose(np.abs(X_adv - X).max(axis=0), tau * unit, rtol=1e-9)
    np.testing.assert_array_equal(FGSM(model, tau=0.0, scale=scale).perturb(X, y), X)


def test_fgsm_resolves_the_receptive_field():
    pipe = make_pipeline(CausalWindows(window=5), Ridge())
    assert _resolve_window(pipe, None) == 5
    assert _resolve_window(pipe, 9) == 9
    assert _resolve_window(Ridge(), None) == 1


class _StandIn(RegressorMixin, BaseEstimator):
    """Linear per-sample model exposing the input_gradient contract."""

    def fit(self, X, y):
        self.coef_ = np.linalg.lstsq(X, y, rcond=None)[0]
        self.calls_ = []
        return self

    def predict(self, X, task=None, sequence=None):
        return X @ self.coef_

    def input_gradient(self, X, y, task=None, sequence=None):
        self.calls_.append((task, sequence))
        return 2.0 * (self.predict(X) - y)[:, None] * self.coef_[None, :]


def test_fgsm_uses_input_gradient_when_available_and_routes_task():
    X, y = _sine_data(200)
    est = _StandIn().fit(X, y)
    seq = np.repeat([0, 1], 100)
    attack = FGSM(est, tau=0.1, task="walk").fit(X)
    assert attack.method_ == "gradient" and attack.n_features_in_ == 3
    grad = attack.gradient(X, y, sequence=seq)
    assert est.calls_ == [("walk", seq)]
    np.testing.assert_allclose(grad, FGSM(est, method="finite_difference").gradient(X, y))
    FGSM(est, task="walk").gradient(X, y, task="ramp")
    assert est.calls_[-1][0] == "ramp"  # a per-call task overrides the constructor's


def test_fgsm_input_errors(ridge_pipeline):
    model, X, y = ridge_pipeline
    with pytest.raises(ValueError, match="input_gradient"):
        FGSM(model, method="gradient").gradient(X, y)
    with pytest.raises(ValueError, match="numbers of samples"):
        FGSM(model).perturb(X, y[:-1])
    with pytest.raises(ValueError, match="tau"):
        FGSM(model, tau=-1.0).perturb(X, y)
    with pytest.raises(Exception, match="not fitted"):
        FGSM(clone(model)).perturb(X, y)


# ---------------------------------------------------- a real fitted deep estimator


@pytest.fixture(scope="module")
def deep_model():
    X, y = _sine_data(500, seed=1)
    est = incremental(max_epochs=3).fit(X, y)
    return est, X, y


def test_fgsm_beats_random_signs_on_a_fitted_task_incremental_regressor(deep_model):
    est, X, y = deep_model
    tau = 0.2
    attack = FGSM(est, tau=tau).fit(X)
    assert attack.method_ == "gradient"
    adv_loss = _sse(est, attack.perturb(X, y), y)
    rng = np.random.RandomState(0)
    random_losses = [
        _sse(est, X + tau * X.std(axis=0) * rng.choice([-1.0, 1.0], size=X.shape), y)
        for _ in range(10)
    ]
    assert adv_loss > 1.2 * max(random_losses)
    np.testing.assert_array_equal(FGSM(est, tau=0.0).perturb(X, y), X)


def test_input_gradient_agrees_with_finite_differences_on_the_deep_estimator(deep_model):
    # Cross-checks the estimator's contract: gradient w.r.t. raw samples through windows.
    # The estimator's loss is in its standardised target units, so the two gradients
    # agree up to one positive factor (1 / y_scale**2); FGSM only uses the sign.
    est, X, y = deep_model
    exact = FGSM(est, method="gradient").gradient(X, y)
    approx = FGSM(est, method="finite_difference", eps=1e-2).gradient(X, y)
    large = np.abs(exact) > 0.1 * np.abs(exact).max()
    assert large.sum() > 50
    assert np.mean(np.sign(exact[large]) == np.sign(approx[large])) > 0.98
    assert np.corrcoef(exact.ravel(), approx.ravel())[0, 1] > 0.99
