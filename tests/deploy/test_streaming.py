import numpy as np
import pytest
import torch

from skprospective.deploy import StreamingPredictor

# The deployed module scales in float32 where predict scales in float64.
TOL = {"rtol": 1e-5, "atol": 1e-4}


def _predictor(model, task, trace):
    if not trace:
        return StreamingPredictor(model, task=task)
    with pytest.deprecated_call(match="TorchScript"):  # trace=True still works, deprecated
        return StreamingPredictor(model, task=task, trace=True)


@pytest.mark.parametrize("trace", [False, True])
def test_step_equals_predict_on_every_sample(knee_ankle_model, series, trace):
    X, _ = series
    stream = _predictor(knee_ankle_model, "walk", trace)
    assert stream.runtime == ("torchscript" if trace else "eager")
    online = np.array([stream.step(x) for x in X])
    assert online.shape == (len(X), 2)
    np.testing.assert_allclose(online, knee_ankle_model.predict(X, task="walk"), **TOL)


def test_one_dimensional_target_gives_floats(ankle_model, series):
    X, _ = series
    stream = StreamingPredictor(ankle_model)
    online = [stream.step(x) for x in X]
    assert all(type(v) is float for v in online)
    np.testing.assert_allclose(online, ankle_model.predict(X), **TOL)


def test_task_switch_between_steps_keeps_the_window(knee_ankle_model, series):
    X, _ = series
    switch = {0: "stairs", 90: "walk", 91: "stairs", 300: "walk"}
    stream = StreamingPredictor(knee_ankle_model, task="walk")
    online, expected_task = [], []
    for i, x in enumerate(X):
        if i in switch:
            stream.set_task(switch[i])
        online.append(stream.step(x))
        expected_task.append(stream.task)
    np.testing.assert_allclose(online, knee_ankle_model.predict(X, task=expected_task), **TOL)


def test_reset_matches_predict_with_sequence(knee_ankle_model, series):
    X, _ = series
    sequence = np.repeat([0, 1, 2], [120, 150, len(X) - 270])
    stream = StreamingPredictor(knee_ankle_model, task="stairs")
    online = []
    for i, x in enumerate(X):
        if i and sequence[i] != sequence[i - 1]:
            stream.reset()
        online.append(stream.step(x))
    expected = knee_ankle_model.predict(X, task="stairs", sequence=sequence)
    np.testing.assert_allclose(online, expected, **TOL)


def test_buffer_is_preallocated_and_out_is_filled_in_place(knee_ankle_model, series):
    X, _ = series
    stream = StreamingPredictor(knee_ankle_model, task="walk")
    storage = stream._buffer.untyped_storage().data_ptr()
    out = np.empty(2)
    for x in X[:50]:
        assert stream.step(x, out=out) is out
    assert stream._buffer.untyped_storage().data_ptr() == storage
    np.testing.assert_allclose(out, knee_ankle_model.predict(X[:50], task="walk")[-1], **TOL)


def test_non_finite_input_propagates_then_clears(knee_ankle_model, series):
    X, _ = series
    stream = StreamingPredictor(knee_ankle_model, task="walk")
    for x in X[:20]:
        stream.step(x)
    assert not np.all(np.isfinite(stream.step(np.array([np.nan, 1e300, 0.0]))))
    after = [stream.step(x) for x in X[20 : 20 + stream.window]]
    assert not np.all(np.isfinite(after[-2]))  # still in the window
    assert np.all(np.isfinite(after[-1]))  # pushed out of it


JIT_DEPRECATED = pytest.mark.filterwarnings("ignore:`torch.jit.*deprecated:DeprecationWarning")


@JIT_DEPRECATED
def test_torchscript_export_still_loads_but_is_deprecated(knee_ankle_model, series, tmp_path):
    X, _ = series
    stream = StreamingPredictor(knee_ankle_model, task="stairs")
    with pytest.deprecated_call(match="export_model"):
        path = stream.export(tmp_path / "stairs.pt")
    module = torch.jit.load(str(path))
    windows = torch.as_tensor(X[:16], dtype=torch.float32).unsqueeze(0)[:, -stream.window:]
    with torch.inference_mode():
        eager = knee_ankle_model.inference_module("stairs")(windows)
        np.testing.assert_allclose(module(windows), eager, rtol=1e-6, atol=1e-6)

    with pytest.deprecated_call(match="from_artifact"):
        loaded = StreamingPredictor.from_torchscript(path)
    assert (loaded.window, loaded.n_features_in_, loaded.n_outputs_, loaded.task) == (
        stream.window, 3, 2, "stairs")
    assert loaded.runtime == "torchscript"
    online = np.array([loaded.step(x) for x in X])
    np.testing.assert_allclose(online, knee_ankle_model.predict(X, task="stairs"), **TOL)
    with pytest.raises(ValueError, match="loaded for task 'stairs' only"):
        loaded.set_task("walk")
    # A file already written also loads through from_artifact (content, not name).
    with pytest.deprecated_call(match="TorchScript"):
        again = StreamingPredictor.from_artifact(path)
    assert again.step(X[0]) == pytest.approx(loaded.reset().step(X[0]))


def test_invalid_inputs(knee_ankle_model):
    with pytest.raises(ValueError, match="pass task="):
        StreamingPredictor(knee_ankle_model)
    stream = StreamingPredictor(knee_ankle_model, task="walk")
    with pytest.raises(ValueError, match="Unknown task"):
        stream.set_task("run")
    assert stream.task == "walk"
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        stream.step(np.zeros(4))
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        stream.step(0.0)  # no silent broadcast of a scalar to every feature


@JIT_DEPRECATED
@pytest.mark.filterwarnings("ignore:TorchScript in StreamingPredictor:DeprecationWarning")
def test_from_torchscript_rejects_foreign_files(tmp_path):
    path = tmp_path / "plain.pt"
    torch.jit.save(torch.jit.script(torch.nn.Identity()), str(path))
    with pytest.raises(ValueError, match="not written by"):
        StreamingPredictor.from_torchscript(path)
