"""Task-free streaming: the recogniser and the mode switcher inside StreamingPredictor, in
every runtime (eager, onnxruntime, torch.export), and the mode on the CAN frame."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from skprospective import load_model, save_model
from skprospective.deploy import (
    CANExporter,
    CANReceiver,
    JointCommandCodec,
    ModeSwitcher,
    SafetyLimiter,
    StreamingPredictor,
    decide_modes,
    export_model,
    run_stream,
)
from tests.deploy.conftest import gait_series
from tests.helpers import incremental

RATE = 100.0
#: Decisions over time used throughout: the batch reference (decide_modes) uses the same.
#: The recogniser on every sample (the default period is tested against its own).
SWITCHING = {"sample_rate": RATE, "threshold": 0.6, "dwell": 0.05, "period": None}


def two_modes():
    """Two locomotion modes a recogniser can tell apart: level walking, and a faster,
    offset gait (another mode's sensor pattern), two joint angles each."""
    X_walk, y_walk = gait_series(n=400, seed=0)
    X_fast, y_fast = gait_series(n=800, seed=1)
    X_fast = X_fast[::2] + np.array([1.5, -1.0, 0.5])  # twice the cadence, shifted
    y_fast = y_fast[::2] * 1.2 - 5.0
    return (X_walk, y_walk), (X_fast, y_fast)


@pytest.fixture(scope="module")
def modes_model():
    (X_walk, y_walk), (X_fast, y_fast) = two_modes()
    est = incremental(recognizer_epochs=60)  # a recogniser that tells the modes apart
    est.partial_fit(X_walk[:300], y_walk[:300], task="walk")
    est.partial_fit(X_fast[:300], y_fast[:300], task="fast")
    return est


@pytest.fixture(scope="module")
def stitched():
    """Held-out walk, then fast, then walk again: two true mode changes."""
    (X_walk, _), (X_fast, _) = two_modes()
    return np.vstack([X_walk[300:380], X_fast[300:380], X_walk[320:400]])


def streamed(predictor, X):
    commands, modes, confidences = [], [], []
    for x in X:
        commands.append(predictor.step(x))
        modes.append(predictor.mode)
        confidences.append(predictor.confidence)
    return np.array(commands), modes, confidences


def test_auto_stream_equals_the_batch_decisions(modes_model, stitched):
    proba = modes_model.predict_task_proba(stitched)
    decided = decide_modes(proba, modes_model.tasks_, **SWITCHING)
    assert set(decided) == {"walk", "fast"}  # the stream really switches
    predictor = StreamingPredictor(modes_model, task="auto", switcher=SWITCHING)
    commands, modes, confidences = streamed(predictor, stitched)
    assert modes == list(decided)
    # max_rate=None: the switch is immediate, so every command is its mode's head.
    expected = modes_model.predict(stitched, task=decided)
    np.testing.assert_allclose(commands, expected, atol=1e-4 * modes_model.y_scale_.max())
    index = [modes_model.tasks_.index(m) for m in modes]
    np.testing.assert_allclose(confidences, proba[np.arange(len(proba)), index], atol=1e-5)
    assert predictor.switcher.n_switches == int(np.sum(decided[1:] != decided[:-1]))


@pytest.mark.parametrize("fmt", [None, "onnx", "pt2"])
def test_a_recognition_period_streams_as_its_batch_decisions(modes_model, stitched, tmp_path,
                                                             fmt):
    """``period``: the recogniser runs every fourth sample; in between only the heads run
    (eager and ONNX) and its last probabilities hold, exactly as ``decide_modes``."""
    every = 4
    switching = {**SWITCHING, "period": every / RATE}
    proba = modes_model.predict_task_proba(stitched)
    decided = decide_modes(proba, modes_model.tasks_, **switching)
    assert set(decided) == {"walk", "fast"}
    assert list(decided) != list(decide_modes(proba, modes_model.tasks_, **SWITCHING))
    if fmt is None:
        predictor = StreamingPredictor(modes_model, task="auto", switcher=switching)
    else:
        export_model(modes_model, tmp_path / f"m.{fmt}", format=fmt, sampling_rate=RATE)
        predictor = StreamingPredictor.from_artifact(tmp_path / f"m.{fmt}", task="auto",
                                                     switcher=switching)
    # Count what runs: the recogniser's graph only on recognition steps (every step for
    # torch.export, whose one graph computes both), the heads alone on the others.
    calls = {"all": 0, "heads": 0}

    def counted(name, run):
        def wrapper(head):
            calls[name] += 1
            return run(head)
        return wrapper

    predictor._all.run_all = counted("all", predictor._all.run_all)
    if predictor._heads is not None:
        predictor._heads.run_heads = counted("heads", predictor._heads.run_heads)
    commands, modes, confidences = streamed(predictor, stitched)
    n = len(stitched)
    if fmt == "pt2":
        assert calls == {"all": n, "heads": 0}
    else:
        assert calls == {"all": -(-n // every), "heads": n - -(-n // every)}
    assert modes == list(decided)
    np.testing.assert_allclose(commands, modes_model.predict(stitched, task=decided),
                               atol=1e-4 * modes_model.y_scale_.max())
    # The confidence is the last recognition's probability of the mode in force.
    last = (np.arange(len(stitched)) // every) * every
    index = [modes_model.tasks_.index(m) for m in modes]
    np.testing.assert_allclose(confidences, proba[last, index], atol=1e-5)


def test_a_period_restarts_with_the_stream_and_the_handover(modes_model, stitched):
    """After ``reset()`` and after ``set_task(label)`` -> ``set_task("auto")`` the first
    sample is a recognition again, and each segment decides as ``decide_modes`` from the
    mode in force."""
    every, cut = 3, 100
    switching = {**SWITCHING, "period": every / RATE}
    predictor = StreamingPredictor(modes_model, task="auto", switcher=switching)
    first = streamed(predictor, stitched[:cut])[1]
    predictor.reset()
    after_reset = streamed(predictor, stitched[cut:])[1]
    proba_reset = modes_model.predict_task_proba(stitched[cut:])
    assert after_reset == list(decide_modes(proba_reset, modes_model.tasks_, **switching))
    assert first == list(decide_modes(modes_model.predict_task_proba(stitched[:cut]),
                                      modes_model.tasks_, **switching))
    # Handover: the hand-set mode holds until the recogniser decides otherwise.
    predictor.reset()
    predictor.set_task("walk")
    streamed(predictor, stitched[:cut])
    predictor.set_task("auto")
    handed = streamed(predictor, stitched[cut:])[1]
    proba = modes_model.predict_task_proba(stitched)[cut:]  # the window keeps its past
    assert handed == list(decide_modes(proba, modes_model.tasks_, initial="walk", **switching))


def test_nan_before_any_decision_commands_nan(modes_model, stitched):
    """No finite probabilities yet and no initial mode: no head is in command and the
    command is NaN (a SafetyLimiter holds it), not an exception."""
    predictor = StreamingPredictor(modes_model, task="auto", switcher=SWITCHING)
    sample = stitched[0].copy()
    sample[0] = np.nan
    assert np.all(np.isnan(predictor.step(sample))) and predictor.mode is None
    for x in stitched[1:modes_model.window + 1]:  # the NaN leaves the window
        predictor.step(x)
    assert predictor.mode in modes_model.tasks_


def test_the_heads_alone_are_the_graph_without_the_recogniser(modes_model, stitched,
                                                              tmp_path):
    """What runs between two recognitions: the artifact pruned to its angles has exactly
    the operations of an artifact exported without the recogniser, and the same output."""
    import onnx

    from skprospective.deploy._artifact import _pruned, onnx_session

    export_model(modes_model, tmp_path / "with.onnx", sampling_rate=RATE)
    export_model(modes_model, tmp_path / "without.onnx", sampling_rate=RATE, recognizer=False)
    pruned = _pruned(onnx.load(tmp_path / "with.onnx"), ["angles"])
    without = onnx.load(tmp_path / "without.onnx")
    assert [n.op_type for n in pruned.graph.node] == [n.op_type for n in without.graph.node]
    assert len(pruned.graph.initializer) == len(without.graph.initializer)
    session, _ = onnx_session(tmp_path / "with.onnx", outputs=["angles"])
    assert [o.name for o in session.get_outputs()] == ["angles"]
    windows = np.stack([stitched[:modes_model.window]] * 2).astype(np.float32)
    full, _ = onnx_session(tmp_path / "with.onnx")
    np.testing.assert_allclose(session.run(None, {"windows": windows})[0],
                               full.run(["angles"], {"windows": windows})[0], rtol=1e-6)
    for bad in ("angles", ["angle"]):
        with pytest.raises(ValueError, match="graph's outputs"):
            _pruned(onnx.load(tmp_path / "with.onnx"), bad)


@pytest.mark.parametrize("kind", ["features", "windows"])
def test_every_recogniser_kind_exports_its_probabilities(stitched, tmp_path, kind):
    """The artifact's task_proba equals predict_task_proba for the non-default kinds too
    (the default is checked in both formats below)."""
    import onnxruntime as ort

    from skprospective.preprocessing import causal_window_indices

    (X_walk, y_walk), (X_fast, y_fast) = two_modes()
    est = incremental(recognizer=kind, recognizer_epochs=5)
    est.partial_fit(X_walk[:300], y_walk[:300], task="walk")
    est.partial_fit(X_fast[:300], y_fast[:300], task="fast")
    meta = export_model(est, tmp_path / "m.onnx", sampling_rate=RATE)
    assert meta["recognizer"] == kind
    windows = stitched[causal_window_indices(len(stitched), est.window)].astype(np.float32)
    session = ort.InferenceSession(str(tmp_path / "m.onnx"), providers=["CPUExecutionProvider"])
    proba = session.run(["task_proba"], {"windows": windows})[0]
    np.testing.assert_allclose(proba, est.predict_task_proba(stitched), atol=1e-4)


@pytest.mark.parametrize("fmt", ["onnx", "pt2"])
def test_artifact_carries_the_recogniser_and_streams_task_free(modes_model, stitched,
                                                               tmp_path, fmt):
    path = tmp_path / f"modes.{fmt}"
    meta = export_model(modes_model, path, format=fmt, sampling_rate=RATE)
    assert meta["recognizer"] == modes_model.recognizer_.kind == "summary"  # the default
    assert meta["recognizer_settings"] == {"recognizer_window": None,
                                           "recognizer_span": None,  # the whole window
                                           "recognizer_clip": 6.0}
    assert meta["task_proba"]["shape"] == ["batch", 2]
    eager = StreamingPredictor(modes_model, task="auto", switcher=SWITCHING)
    device = StreamingPredictor.from_artifact(path, task="auto", switcher=SWITCHING)
    assert device.runtime in ("onnxruntime", "torch.export") and device.auto
    want, want_modes, want_conf = streamed(eager, stitched)
    got, got_modes, got_conf = streamed(device, stitched)
    assert got_modes == want_modes
    np.testing.assert_allclose(got, want, atol=1e-4 * modes_model.y_scale_.max())
    np.testing.assert_allclose(got_conf, want_conf, atol=1e-5)
    # Without a switcher the artifact's sampling rate builds the default one.
    default = StreamingPredictor.from_artifact(path, task="auto")
    assert default.switcher.sample_rate == RATE and default.switcher.labels == ["walk", "fast"]
    # ...which recognises every 30 ms (3 samples here), as decide_modes by default.
    assert default.switcher.period_samples == 3
    assert streamed(default, stitched)[1] == list(decide_modes(
        modes_model.predict_task_proba(stitched), modes_model.tasks_, RATE))


def test_recogniser_choices_at_export(modes_model, ankle_model, tmp_path):
    fixed = tmp_path / "fixed.pt2"
    meta = export_model(modes_model, fixed, format="pt2", recognizer=False)
    assert meta["recognizer"] is None and meta["task_proba"] is None
    assert meta["recognizer_settings"] is None
    device = StreamingPredictor.from_artifact(fixed, task="fast")
    assert not device.has_recognizer
    with pytest.raises(ValueError, match="exported without"):
        device.set_task("auto")
    # One exported task: nothing to choose, "auto" leaves the recogniser out.
    assert export_model(modes_model, tmp_path / "one.pt2", format="pt2",
                        tasks="walk")["recognizer"] is None
    with pytest.raises(ValueError, match="at least two exported tasks"):
        export_model(modes_model, tmp_path / "x.pt2", format="pt2", tasks="walk",
                     recognizer=True)
    with pytest.raises(ValueError, match="no mode recogniser"):
        export_model(ankle_model, tmp_path / "y.pt2", format="pt2", recognizer=True)
    with pytest.raises(ValueError, match="recognizer must be"):
        export_model(modes_model, tmp_path / "z.pt2", format="pt2", recognizer="yes")
    assert not list(tmp_path.glob("[xyz].pt2"))  # nothing half-written


def test_auto_needs_a_recogniser_and_a_sampling_rate(modes_model, ankle_model, tmp_path):
    with pytest.raises(ValueError, match="sampling rate"):
        StreamingPredictor(modes_model, task="auto")
    with pytest.raises(ValueError, match="needs a mode recogniser"):
        StreamingPredictor(ankle_model, task="auto", switcher={"sample_rate": RATE})
    with pytest.raises(ValueError, match="must be this model's tasks"):
        StreamingPredictor(modes_model, task="auto",
                           switcher=ModeSwitcher(["fast", "walk"], RATE))
    with pytest.raises(TypeError, match="ModeSwitcher"):
        StreamingPredictor(modes_model, task="auto", switcher=0.1)
    no_rate = tmp_path / "no_rate.pt2"
    export_model(modes_model, no_rate, format="pt2")
    with pytest.raises(ValueError, match="sampling rate"):
        StreamingPredictor.from_artifact(no_rate, task="auto")


def test_set_by_hand_then_handed_back_to_the_recogniser(modes_model, stitched):
    predictor = StreamingPredictor(modes_model, task="walk", switcher=SWITCHING)
    predictor.step(stitched[0])
    assert (predictor.mode, predictor.mode_index, predictor.confidence) == ("walk", 0, None)
    predictor.set_task("auto")
    assert predictor.switcher.mode == "walk"  # the hand-over starts from the current mode
    _, modes, confidences = streamed(predictor, stitched[80:160])  # the fast part
    assert modes[-1] == "fast" and confidences[-1] > SWITCHING["threshold"]
    assert predictor.mode_index == 1
    predictor.set_task("walk")
    assert predictor.mode == "walk" and predictor.confidence is None and not predictor.auto


def test_the_switch_moves_the_command_no_faster_than_max_rate(modes_model, stitched):
    max_rate = 50.0  # deg/s: well below the step between the two heads
    smooth = StreamingPredictor(modes_model, task="auto",
                                switcher={**SWITCHING, "max_rate": max_rate})
    sharp = StreamingPredictor(modes_model, task="auto", switcher=SWITCHING)
    commands, modes, _ = streamed(smooth, stitched)
    jumps, _, _ = streamed(sharp, stitched)
    switches = [i for i in range(1, len(modes)) if modes[i] != modes[i - 1]]
    assert switches
    sharp_exceeds = []
    for k in switches:
        # At a switch the immediate switch jumps to the new head; the smooth one adds at
        # most max_rate / RATE on top of how far the old head moved.
        old_head = modes_model.predict(stitched, task=modes[k - 1])
        allowed = np.abs(old_head[k] - old_head[k - 1]) + max_rate / RATE + 1e-4
        assert np.all(np.abs(commands[k] - commands[k - 1]) <= allowed), k
        sharp_exceeds.append(np.any(np.abs(jumps[k] - jumps[k - 1]) > allowed))
    assert any(sharp_exceeds)  # the limit matters: some switch jumps further without it


class VirtualTime:
    """A clock that only sleep moves: the loop never misses a deadline, so every sample
    is a tick and the frames line up with an offline run of the same predictor."""

    def __init__(self):
        self.now = 0.0

    def clock(self):
        return self.now

    def sleep(self, seconds):
        self.now += seconds


def run_on_bus(predictor, X, channel, modes=None):
    limiter = SafetyLimiter([-60, -60], [90, 60], [2000, 2000], RATE)
    time = VirtualTime()
    with CANReceiver(channel=channel, modes=modes) as rx, \
            CANExporter(channel=channel) as exporter:
        report = run_stream(predictor, limiter, exporter, X, RATE, clock=time.clock,
                            sleep=time.sleep)
        frames = rx.receive_all(timeout=0.2)
    assert len(frames) == len(X) == report.ticks
    return report, frames


def test_can_frames_carry_the_recognised_mode(modes_model, stitched, channel):
    offline = StreamingPredictor(modes_model, task="auto", switcher=SWITCHING)
    _, modes, confidences = streamed(offline, stitched)
    live = StreamingPredictor(modes_model, task="auto", switcher=SWITCHING)
    report, frames = run_on_bus(live, stitched, channel, modes=modes_model.tasks_)
    assert [f.mode_label for f in frames] == modes
    assert [f.mode for f in frames] == [modes_model.tasks_.index(m) for m in modes]
    np.testing.assert_allclose([f.confidence for f in frames], confidences, atol=0.002 + 1e-9)
    assert report.mode_switches == live.switcher.n_switches >= 2
    assert "mode switches" in str(report)


def test_can_frames_of_fixed_task_and_single_task_models(modes_model, ankle_model, stitched,
                                                        channel, series):
    _, frames = run_on_bus(StreamingPredictor(modes_model, task="fast"), stitched[:20],
                           channel)
    assert {(f.mode, f.confidence) for f in frames} == {(1, None)}  # set by hand
    single = StreamingPredictor(ankle_model)
    limiter = SafetyLimiter(-60, 60, 2000, RATE)
    time = VirtualTime()
    with CANReceiver(channel=channel, signals=["AnkleAngle"]) as rx, \
            CANExporter(channel=channel, signals=["AnkleAngle"]) as exporter:
        run_stream(single, limiter, exporter, series[0][:20], RATE, clock=time.clock,
                   sleep=time.sleep)
        frames = rx.receive_all(timeout=0.2)
    assert len(frames) == 20 and {(f.mode, f.confidence) for f in frames} == {(None, None)}


@settings(max_examples=200, deadline=None)
@given(mode=st.integers(0, 15), confidence=st.one_of(st.none(), st.floats(0.0, 1.0)),
       angle=st.floats(-180, 180))
def test_the_mode_signals_round_trip(mode, confidence, angle):
    codec = JointCommandCodec(signals=["AnkleAngle"])
    decoded = codec.decode(codec.encode([angle], counter=3, mode=mode, confidence=confidence))
    assert decoded.checksum_ok and decoded.mode == mode
    if confidence is None:
        assert decoded.confidence is None
    else:
        assert abs(decoded.confidence - confidence) <= 0.002 + 1e-9
    assert abs(decoded.values[0] - angle) <= 0.005 + 1e-9


def test_mode_signals_are_checked_and_optional(tmp_path):
    codec = JointCommandCodec(signals=["AnkleAngle"])
    assert codec.has_mode and codec.n_modes == 16
    assert "ActiveMode" not in JointCommandCodec().signals
    for bad in (16, -1):
        with pytest.raises(ValueError, match="does not fit"):
            codec.encode([1.0], mode=bad)
    none = codec.decode(codec.encode([1.0]))
    assert (none.mode, none.confidence, none.signals["ModeValid"]) == (None, None, 0)
    # A DBC without the mode signals ignores the mode.
    dbc = tmp_path / "angles_only.dbc"
    dbc.write_text('VERSION ""\nNS_ :\nBS_:\nBU_: A B\n'
                   'BO_ 512 JointPositionCommand: 8 A\n'
                   ' SG_ AnkleAngle : 0|16@1- (0.01,0) [-180|180] "deg" B\n'
                   ' SG_ Counter : 48|8@1+ (1,0) [0|255] "" B\n'
                   ' SG_ Checksum : 56|8@1+ (1,0) [0|255] "" B\n')
    plain = JointCommandCodec(dbc)
    assert not plain.has_mode and plain.n_modes == 0
    assert plain.decode(plain.encode([2.0], mode=3, confidence=0.9)).mode is None


def test_a_saved_model_keeps_its_recogniser(modes_model, stitched, tmp_path):
    path = tmp_path / "modes.skp"
    save_model(modes_model, path)
    loaded = load_model(path)
    assert loaded.recognizer_.kind == modes_model.recognizer_.kind
    np.testing.assert_array_equal(loaded.predict_task_proba(stitched),
                                  modes_model.predict_task_proba(stitched))
    np.testing.assert_array_equal(loaded.predict(stitched, task="auto"),
                                  modes_model.predict(stitched, task="auto"))


def test_a_sub_window_recogniser_exports_saves_and_loads(stitched, tmp_path):
    """recognizer_window: the artifact's task_proba and a loaded model's equal the
    estimator's; a file from before the parameter loads as a whole-window summary."""
    import onnxruntime as ort
    import torch

    from skprospective.preprocessing import causal_window_indices

    (X_walk, y_walk), (X_fast, y_fast) = two_modes()
    est = incremental(recognizer_window=3)
    est.partial_fit(X_walk[:300], y_walk[:300], task="walk")
    est.partial_fit(X_fast[:300], y_fast[:300], task="fast")
    assert est.recognizer_.length == 3
    whole = incremental(recognizer_window=est.window)  # not shorter: the whole window
    whole.partial_fit(X_walk[:300], y_walk[:300], task="walk")
    whole.partial_fit(X_fast[:300], y_fast[:300], task="fast")
    assert whole.recognizer_.length is None
    assert not np.allclose(whole.predict_task_proba(stitched), est.predict_task_proba(stitched))

    export_model(est, tmp_path / "m.onnx", sampling_rate=RATE)
    windows = stitched[causal_window_indices(len(stitched), est.window)].astype(np.float32)
    session = ort.InferenceSession(str(tmp_path / "m.onnx"), providers=["CPUExecutionProvider"])
    proba = session.run(["task_proba"], {"windows": windows})[0]
    np.testing.assert_allclose(proba, est.predict_task_proba(stitched), atol=1e-4)

    save_model(est, tmp_path / "m.skp")
    loaded = load_model(tmp_path / "m.skp")
    assert loaded.recognizer_window == 3 and loaded.recognizer_.length == 3
    np.testing.assert_array_equal(loaded.predict_task_proba(stitched),
                                  est.predict_task_proba(stitched))

    # An older file: no recognizer_window or recognizer_classifier parameter, no saved
    # length: a whole-window logistic regression.
    save_model(whole, tmp_path / "old.skp")
    archive = torch.load(tmp_path / "old.skp", weights_only=True)
    archive["params"].pop("recognizer_window")
    archive["params"].pop("recognizer_classifier")
    archive["state"]["recognizer"].pop("length", None)
    torch.save(archive, tmp_path / "old.skp")
    old = load_model(tmp_path / "old.skp")
    assert old.recognizer_window is None and old.recognizer_.length is None
    assert old.recognizer_classifier == "logistic"
    np.testing.assert_array_equal(old.predict_task_proba(stitched),
                                  whole.predict_task_proba(stitched))


@pytest.mark.parametrize("window_setting", [None, 2])
def test_a_span_recogniser_exports_saves_and_loads(stitched, tmp_path, window_setting):
    """recognizer_span: the artifact's task_proba, a stream's confidence and a loaded
    model's probabilities equal the estimator's; a file from before the parameter loads
    as a recogniser of the whole window."""
    import onnxruntime as ort
    import torch

    from skprospective.preprocessing import causal_window_indices

    (X_walk, y_walk), (X_fast, y_fast) = two_modes()
    est = incremental(recognizer_span=4, recognizer_window=window_setting)
    est.partial_fit(X_walk[:300], y_walk[:300], task="walk")
    est.partial_fit(X_fast[:300], y_fast[:300], task="fast")
    assert (est.recognizer_.span, est.recognizer_.length) == (4, window_setting)
    proba = est.predict_task_proba(stitched)

    meta = export_model(est, tmp_path / "m.onnx", sampling_rate=RATE)
    assert meta["recognizer_settings"] == {"recognizer_window": window_setting,
                                           "recognizer_span": 4, "recognizer_clip": 6.0}
    windows = stitched[causal_window_indices(len(stitched), est.window)].astype(np.float32)
    session = ort.InferenceSession(str(tmp_path / "m.onnx"), providers=["CPUExecutionProvider"])
    np.testing.assert_allclose(session.run(["task_proba"], {"windows": windows})[0], proba,
                               atol=1e-4)
    export_model(est, tmp_path / "m.pt2", format="pt2", sampling_rate=RATE)
    for artifact in ("m.onnx", "m.pt2"):
        stream = StreamingPredictor.from_artifact(tmp_path / artifact, task="auto",
                                                  switcher=SWITCHING)
        for x in stitched[:40]:
            stream.step(x)
        assert stream.confidence == pytest.approx(proba[39, stream.mode_index], abs=1e-4)

    save_model(est, tmp_path / "m.skp")
    loaded = load_model(tmp_path / "m.skp")
    assert loaded.recognizer_span == 4 and loaded.recognizer_.span == 4
    np.testing.assert_array_equal(loaded.predict_task_proba(stitched), proba)

    archive = torch.load(tmp_path / "m.skp", weights_only=True)  # as written before it
    archive["params"].pop("recognizer_span")
    archive["state"]["recognizer"].pop("span")
    torch.save(archive, tmp_path / "old.skp")
    old = load_model(tmp_path / "old.skp")
    assert old.recognizer_span is None and old.recognizer_.span is None


@pytest.mark.parametrize("format", ["onnx", "pt2"])
def test_a_sub_window_recogniser_streams_eagerly_after_its_first_call_was_an_export(
        stitched, tmp_path, format):
    """The sub-window index is cached per shape; when the first call that needs it is
    traced by an export, the tracer's fake tensor must not be kept for eager calls."""
    from skprospective.nn import _recognizer

    (X_walk, y_walk), (X_fast, y_fast) = two_modes()
    est = incremental(recognizer_window=3)
    est.partial_fit(X_walk[:300], y_walk[:300], task="walk")
    est.partial_fit(X_fast[:300], y_fast[:300], task="fast")
    _recognizer._SUB_WINDOW_INDEX.clear()
    export_model(est, tmp_path / f"m.{format}", sampling_rate=RATE, format=format)
    assert all(type(index) is torch.Tensor for index in _recognizer._SUB_WINDOW_INDEX.values())
    proba = est.predict_task_proba(stitched)
    stream = StreamingPredictor(est, task="auto", switcher=SWITCHING)
    streamed = [stream.step(x) for x in stitched[:40]]
    assert np.all(np.isfinite(streamed))
    assert stream.confidence == pytest.approx(proba[39, stream.mode_index], abs=1e-5)
