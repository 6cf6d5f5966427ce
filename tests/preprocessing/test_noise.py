"""GaussianNoise: the test-time input perturbation of the robustness experiments."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from sklearn.linear_model import Ridge
from sklearn.pipeline import make_pipeline
from sklearn.utils.estimator_checks import parametrize_with_checks

from skprospective.preprocessing import GaussianNoise

# Documented, by-design departures from the generic transformer contract.
_NOISE_EXPECTED_FAILURES = {
    "check_transformer_general": "fit_transform returns the training data clean "
    "(test-time perturbation, perturb_fit=False)",
    "check_transformer_data_not_an_array": "same fit_transform-vs-transform comparison",
    "check_methods_sample_order_invariance": "one independent noise draw per row: "
    "reordering the rows reorders the draws, not the noise",
    "check_methods_subset_invariance": "noise is drawn per call, so a subset gets other draws",
}


@parametrize_with_checks(
    [GaussianNoise(level=0.0), GaussianNoise(level=0.5, random_state=0)],
    expected_failed_checks=lambda est: _NOISE_EXPECTED_FAILURES if est.level else {},
)
def test_gaussian_noise_sklearn_compatible(estimator, check):
    check(estimator)


def test_noise_std_matches_level_times_input_std():
    rng = np.random.RandomState(0)
    X = rng.normal(size=(200_000, 3)) * [0.01, 1.0, 300.0] + [5.0, -2.0, 1e3]
    for level in (0.1, 0.5, 1.0, 2.0):
        noise = GaussianNoise(level=level, random_state=1).fit(X).transform(X) - X
        ratio = noise.std(axis=0) / (level * X.std(axis=0))
        np.testing.assert_allclose(ratio, 1.0, rtol=0.02)
        np.testing.assert_allclose(noise.mean(axis=0) / X.std(axis=0), 0.0, atol=0.02)


def test_noise_scale_comes_from_the_transformed_data_not_fit_data():
    rng = np.random.RandomState(0)
    X_fit = rng.normal(size=(50_000, 2))
    X_test = 10.0 * rng.normal(size=(50_000, 2))
    noise = GaussianNoise(level=0.5, random_state=0).fit(X_fit).transform(X_test) - X_test
    np.testing.assert_allclose(noise.std(axis=0), 0.5 * X_test.std(axis=0), rtol=0.03)


def test_noise_is_independent_across_features_and_samples():
    X = np.random.RandomState(0).normal(size=(100_000, 2))
    noise = GaussianNoise(level=1.0, random_state=3).fit(X).transform(X) - X
    assert abs(np.corrcoef(noise.T)[0, 1]) < 0.02
    assert abs(np.corrcoef(noise[1:, 0], noise[:-1, 0])[0, 1]) < 0.02  # white in time


@settings(max_examples=40, deadline=None)
@given(
    X=arrays(np.float64, st.tuples(st.integers(1, 30), st.integers(1, 5)),
             elements=st.floats(-1e6, 1e6)),
    level=st.floats(0.0, 3.0),
)
def test_noise_keeps_shape_and_level_zero_is_identity(X, level):
    out = GaussianNoise(level=level, random_state=0).fit(X).transform(X)
    assert out.shape == X.shape and np.isfinite(out).all()
    np.testing.assert_array_equal(GaussianNoise(level=0.0).fit(X).transform(X), X)


def test_noise_random_state_semantics():
    X = np.random.RandomState(0).normal(size=(100, 2))
    fixed = GaussianNoise(level=0.3, random_state=7).fit(X)
    np.testing.assert_array_equal(fixed.transform(X), fixed.transform(X))
    advancing = GaussianNoise(level=0.3, random_state=np.random.RandomState(7)).fit(X)
    assert not np.array_equal(advancing.transform(X), advancing.transform(X))


def test_pipeline_fit_is_clean_unless_perturb_fit():
    rng = np.random.RandomState(0)
    X = rng.normal(size=(500, 3))
    y = X @ [1.0, 2.0, -1.0] + 0.1 * rng.normal(size=500)
    clean = Ridge().fit(X, y)
    piped = make_pipeline(GaussianNoise(level=1.0, random_state=0), Ridge()).fit(X, y)
    np.testing.assert_allclose(piped[-1].coef_, clean.coef_)  # trained on clean data
    assert piped.score(X, y) < clean.score(X, y) - 0.2  # but scored on noisy data
    augmented = make_pipeline(
        GaussianNoise(level=1.0, random_state=0, perturb_fit=True), Ridge()
    ).fit(X, y)
    assert not np.allclose(augmented[-1].coef_, clean.coef_)


def test_noise_rejects_bad_parameters_and_inputs():
    X = np.ones((10, 2))
    with pytest.raises(ValueError, match="level"):
        GaussianNoise(level=-0.1).fit(X)
    fitted = GaussianNoise().fit(X)
    with pytest.raises(ValueError, match="features"):
        fitted.transform(np.ones((10, 3)))
    with pytest.raises(ValueError, match="NaN"):
        fitted.transform(np.full((10, 2), np.nan))
