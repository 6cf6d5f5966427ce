"""The temperature benchmark: its out-of-fold logits, its fitted temperature and its
tempered recogniser do what they say."""

import numpy as np
import pytest
import torch
from scipy.special import softmax

from skprospective.estimators._recognizer import fit_lda
from tests.benchmarks.helpers import load_script
from tests.deploy.test_task_free_streaming import two_modes


@pytest.fixture(scope="module")
def script():
    return load_script("recognizer_temperature")


def test_the_fitted_temperature_recovers_the_one_labels_were_drawn_with(script):
    rng = np.random.default_rng(0)
    logits = rng.normal(scale=6.0, size=(20000, 4))
    labels = np.array([rng.choice(4, p=p) for p in softmax(logits / 3.0, axis=1)])
    assert script.fitted_temperature(logits, labels) == pytest.approx(3.0, rel=0.1)
    # Labels that always follow the largest logit ask for sharper probabilities.
    assert script.fitted_temperature(logits, logits.argmax(axis=1)) < 0.5


def test_out_of_fold_logits_come_from_fits_without_the_fold(script):
    rng = np.random.default_rng(1)
    labels = np.repeat([0, 1, 2], [50, 40, 1])  # task 2: one window, in fold 0
    inputs = rng.normal(size=(len(labels), 3)) + labels[:, None]
    logits = script.out_of_fold_logits(inputs, labels, 3, folds=5)
    fold = np.r_[np.arange(50) * 5 // 50, np.arange(40) * 5 // 40, 0]
    # Fold 0 holds task 2's only window: a fit without it cannot score it, so NaN.
    assert np.isnan(logits[fold == 0]).all() and not np.isnan(logits[fold != 0]).any()
    layer = torch.nn.Linear(3, 3).double()
    fit_lda(layer, inputs[fold != 3], labels[fold != 3])
    with torch.no_grad():
        expected = layer(torch.as_tensor(inputs[fold == 3])).numpy()
    np.testing.assert_allclose(logits[fold == 3], expected)


def test_a_temperature_flattens_the_probabilities_but_keeps_the_mode(script):
    (X_walk, y_walk), (X_fast, y_fast) = two_modes()
    model = script.TRAINING.TaskIncrementalRegressor(window=8, max_epochs=1, min_steps=0,
                                                     random_state=0)
    with script.TRAINING.RecordHandover() as handed:
        model.partial_fit(X_walk, y_walk, task="walk")
        model.partial_fit(X_fast, y_fast, task="fast")
    windows = torch.randn(200, 8, model.n_features_in_)
    plain, _ = script.default_recognizer(model, handed.windows, handed.labels)
    warm = script.tempered(plain, 4.0)
    with torch.no_grad():
        torch.testing.assert_close(plain(windows), model.recognizer_(windows))
        torch.testing.assert_close(warm(windows), plain(windows) / 4.0)
        p_plain, p_warm = (torch.softmax(m(windows), dim=1) for m in (plain, warm))
    assert torch.equal(p_plain.argmax(dim=1), p_warm.argmax(dim=1))
    assert (p_warm.max(dim=1).values <= p_plain.max(dim=1).values + 1e-12).all()
