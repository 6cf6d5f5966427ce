"""Device artifacts (export_model): parity with predict on real data, for every backbone and
PNN, in both formats and runtimes; what an artifact holds (metadata, no training data)."""

import json
import warnings

import numpy as np
import onnx
import onnx.numpy_helper
import onnxruntime as ort
import pytest
import torch

import skprospective
from skprospective import TaskIncrementalRegressor, save_model
from skprospective.datasets import load_opencap_activities, residual_limb
from skprospective.deploy import StreamingPredictor, export_model, file_kind
from skprospective.preprocessing import causal_window_indices

TASKS = ["walking", "sit_to_stand", "squat"]
#: What each parity model is: its estimator parameters (test budgets; any weights do).
#: The TCN model rehearses (replay), so it also has a buffer to look for in its artifacts.
MODELS = {
    "tcn": {"backbone": "tcn", "strategy": "replay"},
    "lstm": {"backbone": "lstm"},
    "transformer": {"backbone": "transformer"},
    "mlp": {"backbone": "mlp"},
    "linear": {"backbone": "linear"},
    "pnn": {"backbone": "tcn", "strategy": "pnn"},  # progressive columns, block laterals
    "pnn_mlp": {"backbone": "mlp", "strategy": "pnn"},  # feature laterals
}
RTOL_SCALE = 1e-5
#: (model, format) pairs of the parity test. An ONNX export costs ~7 s of CPU, so the
#: second PNN (feature laterals: the same static-column graph, other layers) is checked
#: through torch.export only; every backbone and the block-lateral PNN in both formats.
PARITY = [(name, fmt) for name in MODELS for fmt in ("onnx", "pt2")
          if (name, fmt) != ("pnn_mlp", "onnx")]


@pytest.fixture(scope="module")
def opencap():
    """The bundled OpenCap activities (real gait): X, y, task, sequence, names."""
    bunch = residual_limb(load_opencap_activities(target="knee_angle_r"),
                          target="knee_angle_r", level="transfemoral")
    return (bunch.data, np.asarray(bunch.target, dtype=float).ravel(), np.asarray(bunch.task),
            np.asarray(bunch.sequence))


def fit_opencap(opencap, n_per_task=300, **params):
    """Three OpenCap tasks learned in order, one epoch each. No mode recogniser: an
    artifact does not hold one (yet), and it does not change the heads."""
    X, y, task, sequence = opencap
    est = TaskIncrementalRegressor(**{**TaskIncrementalRegressor._get_test_params(),
                                      "max_epochs": 1, "recognizer": None, **params})
    for label in TASKS:
        rows = np.flatnonzero(task == label)[:n_per_task]
        est.partial_fit(X.iloc[rows], y[rows], task=label, sequence=sequence[rows])
    return est


class Exports:
    """The parity models and their artifacts, each fitted or exported once, when first
    asked for (exports are the slow part of this module)."""

    def __init__(self, opencap, folder):
        self.opencap, self.folder = opencap, folder
        self._models, self._paths = {}, {}

    def model(self, name):
        if name not in self._models:
            self._models[name] = fit_opencap(self.opencap, **MODELS[name])
        return self._models[name]

    def path(self, name, fmt):
        if (name, fmt) not in self._paths:
            path = self.folder / f"{name}.{fmt}"
            export_model(self.model(name), path, format=fmt)
            self._paths[name, fmt] = path
        return self._paths[name, fmt]


@pytest.fixture(scope="module")
def exported(opencap, tmp_path_factory):
    return Exports(opencap, tmp_path_factory.mktemp("artifacts"))


def tolerance(est):
    """``1e-5 * y_scale_``: see the docstring of the first parity test for why."""
    (scale,) = est.y_scale_  # one output (the knee)
    return RTOL_SCALE * float(scale)


def parity_rows(task, n=400):
    """The first ``n`` samples of every activity (whole trials from their start)."""
    return np.concatenate([np.flatnonzero(task == label)[:n] for label in dict.fromkeys(task)])


def raw_windows(est, X, sequence):
    """Every sample's raw causal window, float32 ``(n, window, n_features)``."""
    idx = causal_window_indices(len(X), est.window, sequence)
    return np.ascontiguousarray(np.asarray(X, dtype=np.float64)[idx], dtype=np.float32)


def run_onnx(path, windows):
    """A device's view: onnxruntime only (no skprospective)."""
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    return session.run(["angles"], {"windows": windows})[0]


def run_pt2(path, windows):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        program = torch.export.load(str(path))
    with torch.inference_mode():
        return program.module()(torch.as_tensor(windows)).numpy()


@pytest.mark.parametrize("name, fmt", PARITY)
def test_artifact_equals_predict_on_real_windows_for_every_head(exported, opencap, name, fmt):
    """ONNX (onnxruntime) and torch.export outputs equal ``predict`` on the windows of the
    bundled OpenCap data (the first 400 samples of each of the seven activities, so also
    windows a head was not trained on), for every head, within ``atol = 1e-5 * y_scale_``.

    Why this tolerance: both sides compute in float32 (24-bit significand, eps = 1.2e-7),
    but ``predict`` standardises the inputs in float64 and rounds once, while the artifact
    standardises in float32 (each scaled input off by up to ~1 ulp), and the exporter and
    onnxruntime fuse and reorder the convolutions, matrix products and heads (a different
    float32 summation order). Each gives relative errors of a few eps per layer, and the
    network's gain carries them to the output: measured over every backbone, head and the
    same data, up to ~4e-6 in the model's standardised output units (``y_scale_`` = one
    unit; ~1e-4 deg here). ``1e-5`` standardised units is that bound with a margin of
    about two; it is 0.0002 deg for this knee, far below the 0.01 deg resolution of the
    CAN signal. A wrong head, column, scaling or window order is off by whole degrees.
    """
    est, path = exported.model(name), exported.path(name, fmt)
    X, _, task, sequence = opencap
    rows = parity_rows(task)
    X, sequence = X.iloc[rows], sequence[rows]
    windows = raw_windows(est, X, sequence)
    angles = run_onnx(path, windows) if fmt == "onnx" else run_pt2(path, windows)
    assert angles.shape == (len(X), len(TASKS), 1) and angles.dtype == np.float32
    atol = tolerance(est)
    for k, label in enumerate(est.tasks_):
        expected = est.predict(X, task=label, sequence=sequence)
        np.testing.assert_allclose(angles[:, k, 0], expected, rtol=0, atol=atol,
                                   err_msg=f"{name} {fmt} head {label}")


@pytest.mark.parametrize("fmt", ["onnx", "pt2"])
@pytest.mark.parametrize("name", ["tcn", "pnn"])
def test_one_stream_through_the_artifact_runtime_equals_batch_predict(
        exported, opencap, name, fmt):
    """Sample by sample through StreamingPredictor.from_artifact, with task switches and a
    reset at every new trial, equals batch predict (same tolerance and reason as above)."""
    est, path = exported.model(name), exported.path(name, fmt)
    X, _, task, sequence = opencap
    rows = np.r_[np.flatnonzero(task == "squat")[:150], np.flatnonzero(task == "walking")[:150]]
    Xs, seq = X.to_numpy()[rows], sequence[rows]
    labels = np.where(np.arange(len(rows)) % 97 < 40, "walking", "squat")  # switch often
    stream = StreamingPredictor.from_artifact(path, task=labels[0])
    assert stream.runtime == {"onnx": "onnxruntime", "pt2": "torch.export"}[fmt]
    online = []
    for i, x in enumerate(Xs):
        if i and seq[i] != seq[i - 1]:
            stream.reset()
        stream.set_task(labels[i])
        online.append(stream.step(x))
    assert all(type(v) is float for v in online)
    expected = est.predict(X.iloc[rows], task=labels, sequence=seq)
    np.testing.assert_allclose(online, expected, rtol=0, atol=tolerance(est))


def test_the_onnx_step_binds_the_ring_buffer_once(exported, opencap):
    est, onnx_path = exported.model("tcn"), exported.path("tcn", "onnx")
    X = opencap[0].to_numpy()
    stream = StreamingPredictor.from_artifact(onnx_path, task="squat")
    runner = stream._runner
    start = stream._rows.ctypes.data
    end = start + stream._rows.nbytes
    # One binding per ring position, each on a slice of the ring buffer itself (no copy).
    assert len(runner.bindings) == est.window
    assert all(start <= v.ctypes.data < end for v in runner._inputs)
    storage, output = stream._buffer.untyped_storage().data_ptr(), runner.output.ctypes.data
    for x in X[:3 * est.window]:
        stream.step(x)
    assert stream._buffer.untyped_storage().data_ptr() == storage
    assert runner.output.ctypes.data == output


@pytest.mark.parametrize("fmt", ["onnx", "pt2"])
def test_multi_output_artifact_streams_into_out(knee_ankle_model, series, tmp_path, fmt):
    X, _ = series
    path = tmp_path / f"knee_ankle.{fmt}"
    export_model(knee_ankle_model, path, format=fmt, units=["deg", "deg"])
    stream = StreamingPredictor.from_artifact(path, task="stairs")
    out = np.empty(2)
    online = []
    for x in X:
        assert stream.step(x, out=out) is out
        online.append(out.copy())
    expected = knee_ankle_model.predict(X, task="stairs")
    np.testing.assert_allclose(online, expected, rtol=0,
                               atol=RTOL_SCALE * float(knee_ankle_model.y_scale_.max()))
    fresh = stream.reset().step(X[0])
    assert fresh.shape == (2,) and fresh.dtype == np.float64


def test_metadata_describes_the_model(exported, opencap):
    est, onnx_path, pt2_path = (exported.model("tcn"), exported.path("tcn", "onnx"),
                                exported.path("tcn", "pt2"))
    session = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    raw = session.get_modelmeta().custom_metadata_map
    meta = {k.removeprefix("skprospective."): json.loads(v) for k, v in raw.items()}
    assert meta["format"] == "skprospective-artifact" and meta["format_version"] == 1
    assert meta["feature_names"] == list(opencap[0].columns)
    assert meta["window"] == est.window and meta["n_features"] == 81
    assert meta["tasks"] == TASKS and meta["n_outputs"] == 1 and meta["y_1d"] is True
    assert meta["sampling_rate_hz"] is None and meta["units"] is None
    assert meta["estimator"] == "TaskIncrementalRegressor" and meta["backbone"] == "tcn"
    assert meta["skprospective_version"] == skprospective.__version__
    assert [i.name for i in session.get_inputs()] == ["windows"]
    assert [o.name for o in session.get_outputs()] == ["angles"]
    stream = StreamingPredictor.from_artifact(pt2_path, task="walking")
    # One content hash for the same model and tasks, whatever the format.
    assert stream.metadata == meta
    assert list(stream.feature_names_in_) == meta["feature_names"]
    # No stack traces or local paths from the exporter.
    text = onnx_path.read_bytes()
    assert b".py" not in text and str(onnx_path.parent).encode() not in text


def test_chosen_tasks_and_recorded_facts(exported, opencap, tmp_path):
    est = exported.model("tcn")
    X, _, _, sequence = opencap
    path = tmp_path / "squat_walk.pt2"
    meta = export_model(est, path, tasks=["squat", "walking"], sampling_rate=100,
                        output_names=["knee_angle_r"], units="deg", format="pt2")
    assert meta["tasks"] == ["squat", "walking"] and meta["sampling_rate_hz"] == 100.0
    assert meta["output_names"] == ["knee_angle_r"] and meta["units"] == ["deg"]
    assert meta["output"]["shape"] == ["batch", 2, 1]
    windows = raw_windows(est, X[:200], sequence[:200])
    angles = run_pt2(path, windows)
    for k, label in enumerate(["squat", "walking"]):  # the chosen order, not the learned
        np.testing.assert_allclose(angles[:, k, 0], est.predict(X[:200], task=label,
                                                                sequence=sequence[:200]),
                                   rtol=0, atol=tolerance(est))
    assert export_model(est, tmp_path / "one.pt2", tasks="squat", format="pt2")["tasks"] == [
        "squat"]
    with pytest.raises(ValueError, match=r"Unknown task\(s\) \['run'\]"):
        export_model(est, tmp_path / "x.onnx", tasks=["run"])
    with pytest.raises(ValueError, match="format must be one of"):
        export_model(est, tmp_path / "x.bin", format="torchscript")
    with pytest.raises(ValueError, match="output_names has 2"):
        export_model(est, tmp_path / "x.onnx", output_names=["a", "b"])
    with pytest.raises(TypeError, match="fitted skprospective estimator"):
        export_model(object(), tmp_path / "x.onnx")
    assert not (tmp_path / "x.onnx").exists() and not list(tmp_path.glob(".*.tmp*"))
    stream = StreamingPredictor.from_artifact(path, task="walking")
    with pytest.raises(ValueError, match="Unknown task 'sit_to_stand'"):
        stream.set_task("sit_to_stand")
    with pytest.raises(ValueError, match="pass task="):
        StreamingPredictor.from_artifact(path)


def test_shared_head_artifact(opencap, tmp_path):
    est = fit_opencap(opencap, n_per_task=120, head="shared")
    X, _, _, sequence = opencap
    export_model(est, tmp_path / "shared.pt2", format="pt2")
    angles = run_pt2(tmp_path / "shared.pt2", raw_windows(est, X[:300], sequence[:300]))
    expected = est.predict(X[:300], sequence=sequence[:300])
    for k in range(len(TASKS)):
        np.testing.assert_allclose(angles[:, k, 0], expected, rtol=0,
                                   atol=tolerance(est))
    stream = StreamingPredictor.from_artifact(tmp_path / "shared.pt2")  # no task needed
    assert stream.step(X.iloc[0].to_numpy()) == pytest.approx(expected[0], abs=1e-3)


def test_an_artifact_holds_no_training_data(exported, tmp_path):
    """Weights, scaling and metadata only: no tensor is as large as the rehearsal buffer's
    or the rehearsal samples' smallest array, and the file is about the weights' size."""
    replay = exported.model("tcn")  # replay: it has a buffer
    assert replay.buffer_ is not None and replay.rehearsal_samples_
    smallest = min(min(i.windows.size for i in replay.buffer_.items.values()),
                   min(w.numel() for w, _ in replay.rehearsal_samples_.values()))
    n_weights = sum(p.numel() for p in replay.module_.parameters())
    onnx_path, pt2_path = exported.path("tcn", "onnx"), exported.path("tcn", "pt2")
    model = onnx.load(str(onnx_path))
    assert max(onnx.numpy_helper.to_array(t).size for t in model.graph.initializer) < smallest
    program = torch.export.load(str(pt2_path))
    tensors = [*program.state_dict.values(), *program.constants.values()]
    assert max(t.numel() for t in tensors) < smallest
    # No more numbers than the network's weights and the scaling (a few folded copies).
    n_numbers = sum(onnx.numpy_helper.to_array(t).size for t in model.graph.initializer)
    assert n_numbers < 1.1 * n_weights + 4 * 81 + 100
    assert onnx_path.stat().st_size < 1.1 * 4 * n_weights + 50_000
    assert pt2_path.stat().st_size < 1.5 * 4 * n_weights + 150_000
    save_model(replay, tmp_path / "replay.skp")  # the training state, for comparison
    assert onnx_path.stat().st_size < (tmp_path / "replay.skp").stat().st_size / 2


def test_file_kind_tells_files_apart_by_content(exported, tmp_path):
    est, onnx_path, pt2_path = (exported.model("linear"), exported.path("linear", "onnx"),
                                exported.path("linear", "pt2"))
    save_model(est, tmp_path / "model.onnx")  # misleading names on purpose
    (tmp_path / "artifact.skp").write_bytes(onnx_path.read_bytes())
    (tmp_path / "artifact.pt").write_bytes(pt2_path.read_bytes())
    (tmp_path / "text.onnx").write_text("hello")
    assert file_kind(tmp_path / "model.onnx") == "model"
    assert file_kind(tmp_path / "artifact.skp") == "onnx"
    assert file_kind(tmp_path / "artifact.pt") == "pt2"
    assert file_kind(tmp_path / "text.onnx") == "unknown"
    with pytest.raises(ValueError, match="save_model file, not an artifact"):
        StreamingPredictor.from_artifact(tmp_path / "model.onnx")
    with pytest.raises(ValueError, match="not an skprospective artifact"):
        StreamingPredictor.from_artifact(tmp_path / "text.onnx")
    plain = onnx.helper.make_model(onnx.helper.make_graph(
        [onnx.helper.make_node("Identity", ["x"], ["y"])], "plain",
        [onnx.helper.make_tensor_value_info("x", onnx.TensorProto.FLOAT, [1])],
        [onnx.helper.make_tensor_value_info("y", onnx.TensorProto.FLOAT, [1])]),
        # onnx stamps its newest opset by default, which onnxruntime may not load yet.
        opset_imports=[onnx.helper.make_opsetid("", 17)])
    onnx.save(plain, tmp_path / "plain.onnx")
    with pytest.raises(ValueError, match="not an skprospective artifact"):
        StreamingPredictor.from_artifact(tmp_path / "plain.onnx")
    with pytest.raises(FileNotFoundError):
        StreamingPredictor.from_artifact(tmp_path / "missing.onnx")
