"""The task-free and recogniser benchmarks compare recognisers on the very windows the
model's own recogniser learned from: a refit of the model's own setting reproduces it,
and the model is left as it was."""

import numpy as np
import pytest
import torch
from sklearn.metrics import balanced_accuracy_score

from skprospective.evaluation import steady_state_mask, stitch_stream, task_stream
from skprospective.metrics import r2
from tests.benchmarks.helpers import load_script
from tests.deploy.test_task_free_streaming import two_modes

RATE = 100.0


@pytest.fixture(scope="module")
def stream():
    (X_walk, y_walk), (X_fast, y_fast) = two_modes()
    X = np.vstack([X_walk, X_fast[:400]])
    y = np.vstack([y_walk, y_fast[:400]])
    return task_stream(X, y, np.repeat(["walk", "fast"], [len(X_walk), 400]))


def test_sub_window_rows_refit_the_models_own_recogniser(stream):
    script = load_script("task_free")
    model = script.RecordingRegressor(window=8, max_epochs=1, min_steps=0, random_state=0)
    script._fit(model, stream)
    own = model.predict_task_proba(stitch_stream(stream)[0])
    X, y, task = stitch_stream(stream, repeats=2)
    steady = steady_state_mask(task, RATE, after=0.3)
    rows = script.sub_window_rows(model, X, y, task, RATE, steady)
    assert [(r["classifier"], r["length"], r["span"], r["clip"])
            for r in rows] == list(script.SUB_WINDOWS)
    # The model keeps its own recogniser and setting.
    assert model.recognizer_classifier == "lda"
    assert model.recognizer_window is None and model.recognizer_.length is None
    assert model.recognizer_span is None and model.recognizer_.span is None
    np.testing.assert_array_equal(model.predict_task_proba(stitch_stream(stream)[0]), own)
    # The whole-window refit is the model's recogniser: same windows, labels and seed.
    proba = model.predict_task_proba(X)
    per_window = np.array(model.tasks_, dtype=object)[proba.argmax(axis=1)]
    expected = balanced_accuracy_score(task[steady].astype(str), per_window[steady].astype(str))
    assert rows[0]["steady_accuracy"] == pytest.approx(expected, abs=1e-12)
    assert rows[0]["r2_soft"] == pytest.approx(r2(y, model.predict(X, task="soft")),
                                               abs=1e-9)


@pytest.mark.parametrize(("solver", "C", "classifier"), [("lda", None, "lda"),
                                                         ("lbfgs", 1.0, "logistic")])
def test_a_span_candidate_is_the_estimators_span_recogniser(stream, solver, C, classifier):
    """The recogniser benchmark's shorter spans and its solvers are ``recognizer_span``
    and ``recognizer_classifier`` themselves: solved on the windows the estimator handed
    its recogniser, a candidate of sub-windows of 2 over the newest 4 samples is the
    recogniser of an estimator fitted with those settings."""
    script = load_script("recognizer_training")
    model = script.TaskIncrementalRegressor(window=8, max_epochs=1, min_steps=0,
                                            recognizer_window=2, recognizer_span=4,
                                            recognizer_classifier=classifier,
                                            random_state=0)
    with script.RecordHandover() as handed:
        for label, (X_tr, y_tr, *_) in stream.items():
            model.partial_fit(X_tr, y_tr, task=label)
    name = "test: sub-windows of 2 over the newest 4"
    script.SOLVERS[name] = (solver, 2, C, 4)
    try:
        module = script.solve(model, handed.windows, handed.labels, name, 0)
    finally:
        del script.SOLVERS[name]
    assert (module.length, module.span) == (2, 4) == (model.recognizer_.length,
                                                      model.recognizer_.span)
    windows = torch.randn(50, 8, model.n_features_in_)
    with torch.no_grad():
        torch.testing.assert_close(module(windows), model.recognizer_(windows),
                                   rtol=1e-4, atol=1e-4)
