"""Acceptance tests: the whole chain on python-can's virtual bus, checked from the receiver side."""

import can
import numpy as np
import pytest

from skprospective.deploy import (
    CANExporter,
    CANReceiver,
    SafetyLimiter,
    StreamingPredictor,
    check_chain,
    run_stream,
)

RATE = 500.0  # fast enough to keep the suite short; timing is not asserted
LOWER, UPPER, MAX_RATE = np.array([5.0, -4.0]), np.array([45.0, 12.0]), np.array([400.0, 150.0])
MAX_STEP = MAX_RATE / RATE
QUANTUM = 0.01  # signal resolution: the wire value is the command rounded to it


class RecordingLimiter(SafetyLimiter):
    """The real limiter, also keeping every command it let through."""

    def reset(self, initial=None):
        self.commands = []
        return super().reset(initial)

    def limit(self, command, now=None):
        out = super().limit(command, now)
        self.commands.append(out)
        return out


def hostile(X):
    """The recording with NaN, +-inf and huge values injected."""
    X = X.copy()
    X[40, 0] = np.nan
    X[41:44] = np.inf
    X[60, 1] = -np.inf
    X[80:83] = 1e300
    X[100] = -1e300
    X[120:140, 2] = np.nan
    X[150:160] *= 1e6
    return X


def make_limiter(**kwargs):
    return RecordingLimiter(LOWER, UPPER, MAX_RATE, RATE, initial=[20.0, 0.0], **kwargs)


def assert_frames_safe(frames, limiter, n_expected):
    values = np.array([f.values for f in frames])
    assert len(frames) == n_expected
    assert all(f.checksum_ok for f in frames)
    assert [f.counter for f in frames] == [k % 256 for k in range(n_expected)]
    assert np.all(values >= LOWER) and np.all(values <= UPPER)
    steps = np.abs(np.diff(np.vstack([limiter.initial, values]), axis=0))
    assert np.all(steps <= MAX_STEP + QUANTUM + 1e-9)
    return values


def test_receiver_gets_limited_commands_even_from_hostile_inputs(
        knee_ankle_model, series, channel, tmp_path):
    X = hostile(series[0])
    log = tmp_path / "run.blf"
    predictor = StreamingPredictor(knee_ankle_model, task="walk")
    limiter = make_limiter(watchdog_timeout=0.02, on_timeout="ramp", neutral=[10.0, 0.0])
    tasks = np.where(np.arange(len(X)) < 200, "walk", "stairs")
    with CANReceiver(channel=channel) as rx:
        with CANExporter(channel=channel, log_file=log) as tx:
            report = run_stream(predictor, limiter, tx, X, RATE, tasks=tasks)
        frames = rx.receive_all(timeout=0.2)

    n = report.ticks
    assert n + report.skipped_ticks == len(X)
    assert report.frames_sent == n == len(limiter.commands)
    values = assert_frames_safe(frames, limiter, n)
    np.testing.assert_allclose(values, limiter.commands, atol=QUANTUM / 2 + 1e-9)
    assert report.limiter["non_finite"][0] > 0 and report.limiter["clamped"][0] > 0
    assert report.limiter["rate_limited"][0] > 0
    assert report.limiter["interventions"] > 0
    assert predictor.task == "stairs"
    assert len(list(can.LogReader(log))) == n
    for key in ("latency_median_ms", "latency_p99_ms", "jitter_std_ms", "lateness_p99_ms"):
        assert np.isfinite(getattr(report, key))
    assert "frames sent" in str(report) and "deadline misses" in str(report)


def test_bus_faults_are_counted_and_the_loop_keeps_going(
        knee_ankle_model, series, channel, flaky_bus, tmp_path):
    X = series[0][:200]
    log = tmp_path / "run.asc"
    faults = {1: can.CanOperationError, 5: can.CanTimeoutError, 6: can.CanTimeoutError,
              9: can.CanOperationError}
    bus = flaky_bus(channel, faults)
    limiter = make_limiter()
    predictor = StreamingPredictor(knee_ankle_model, task="walk")
    with CANReceiver(channel=channel) as rx:
        with CANExporter(bus=bus, log_file=log) as tx:
            report = run_stream(predictor, limiter, tx, X, RATE)
        frames = rx.receive_all(timeout=0.2)

    # One send per tick, failed or not (ticks skipped after an overrun send nothing).
    assert report.ticks == bus.calls == len(limiter.commands) > 10
    assert report.exporter["bus_errors"] == 2 and report.exporter["send_timeouts"] == 2
    assert report.frames_sent == report.ticks - 4
    sent_commands = [c for k, c in enumerate(limiter.commands) if k not in faults]
    # Frames that failed are absent; the counter skips nothing that went out.
    values = np.array([f.values for f in frames])
    assert [f.counter for f in frames] == list(range(report.frames_sent))
    np.testing.assert_allclose(values, sent_commands, atol=QUANTUM / 2 + 1e-9)
    assert np.all(values >= LOWER) and np.all(values <= UPPER)
    logged = list(can.LogReader(log))
    assert len(logged) == report.frames_sent
    np.testing.assert_allclose([tx.codec.decode(m.data).values for m in logged], values)


def test_missing_samples_trip_the_watchdog_and_ramp_to_neutral(
        ankle_model, series, channel):
    X = series[0][:150]
    samples = [x for x in X[:50]] + [None] * 100  # the sensor goes silent for 100 ticks
    limiter = SafetyLimiter(-4.0, 12.0, 1000.0, RATE, neutral=2.0, watchdog_timeout=0.02,
                            on_timeout="ramp")
    predictor = StreamingPredictor(ankle_model)
    with CANReceiver(channel=channel, signals=["AnkleAngle"]) as rx:
        with CANExporter(channel=channel, signals=["AnkleAngle"]) as tx:
            report = run_stream(predictor, limiter, tx, samples, RATE)
        frames = rx.receive_all(timeout=0.2)
    assert len(frames) == report.ticks
    assert report.limiter["missing"] > 0
    # 100 silent ticks last at least 0.2 s (absolute deadlines), far beyond the 0.02 s timeout.
    assert report.limiter["watchdog_trips"] == [1]
    assert frames[-1].values[0] == pytest.approx(2.0, abs=QUANTUM)


def test_chain_mismatches_are_refused_before_going_live(knee_ankle_model, channel):
    predictor = StreamingPredictor(knee_ankle_model, task="walk")
    with CANExporter(channel=channel) as tx:
        check_chain(predictor, make_limiter(), tx)
        with pytest.raises(ValueError, match="must match"):
            check_chain(predictor, SafetyLimiter(0, 10, 100, RATE), tx)
        with pytest.raises(ValueError, match="leaves the DBC range"):
            check_chain(predictor, SafetyLimiter([0, 0], [200, 10], 100, RATE), tx)
        with pytest.raises(ValueError, match="multiple of the signal resolution"):
            check_chain(predictor, SafetyLimiter([0, 0], [10, 9.996], 100, RATE), tx)
        with pytest.raises(ValueError, match="differs from the limiter"):
            run_stream(predictor, make_limiter(), tx, np.zeros((3, 3)), RATE / 2)
