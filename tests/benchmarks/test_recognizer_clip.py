"""The recogniser-limit benchmark: its refitted recogniser is the estimator's own at the
same ``recognizer_clip``, and its report is rendered from its results."""

import json

import pytest
import torch

from tests.benchmarks.helpers import BENCHMARKS, load_script
from tests.deploy.test_task_free_streaming import two_modes


@pytest.fixture(scope="module")
def script():
    return load_script("recognizer_clip")


@pytest.fixture(scope="module")
def handed(script):
    (X_walk, y_walk), (X_fast, y_fast) = two_modes()
    model = script.TRAINING.TaskIncrementalRegressor(window=8, max_epochs=1, min_steps=0,
                                                     recognizer_clip=6.0, random_state=0)
    with script.TRAINING.RecordHandover() as record:
        model.partial_fit(X_walk, y_walk, task="walk")
        model.partial_fit(X_fast, y_fast, task="fast")
    return model, record


def test_the_refitted_limited_recogniser_is_the_estimators_own(script, handed):
    model, record = handed
    refitted = script.limited_recognizer(model, record.windows, record.labels, 6.0)
    assert refitted.clip == model.recognizer_.clip == 6.0
    windows = torch.randn(300, 8, model.n_features_in_) * 4  # many beyond the limit
    with torch.no_grad():
        torch.testing.assert_close(refitted(windows), model.recognizer_(windows))
        unlimited = script.limited_recognizer(model, record.windows, record.labels, None)
        assert unlimited.clip is None
        assert not torch.allclose(unlimited(windows), refitted(windows))
        # Fitting on the limited statistics is another classifier once the limit acts
        # on training windows (at ±1 sd it does; these two modes never reach ±6).
        tight = script.limited_recognizer(model, record.windows, record.labels, 1.0)
        fitted_tight = script.limited_recognizer(model, record.windows, record.labels,
                                                 1.0, fitted_limited=True)
        assert not torch.allclose(fitted_tight.out.weight, tight.out.weight)


def test_results_md_is_rendered_from_results_json(script):
    folder = BENCHMARKS / "recognizer_clip"
    results = json.loads((folder / "results.json").read_text())
    assert script.render(results) == (folder / "results.md").read_text()
    assert not results["meta"]["revision"].endswith("-dirty")
    assert set(r["candidate"] for r in results["records"]) == set(script.CANDIDATES)
