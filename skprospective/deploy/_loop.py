"""Real-time loop: predictor -> limiter -> exporter at a fixed rate, with timing statistics."""

import gc
import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np


@dataclass(frozen=True)
class StreamReport:
    """Summary of one :func:`run_stream` run.

    Times are in milliseconds. The *latency* of a tick runs from its wake-up
    (sample taken) to the frame handed to the bus; *lateness* is wake-up
    minus scheduled release; *jitter* is about the intervals between
    consecutive frames sent (ideal: exactly one period). The fields are also its
    attributes.

    Parameters
    ----------
    rate_hz : float
    ticks : int
        Ticks executed (one sample each).
    frames_sent : int
    deadline_misses : int
        Ticks that did not finish within their period.
    skipped_ticks : int
        Samples dropped because their period had already passed after an
        overrun (the loop never catches up with a burst of frames).
    duration_s : float
    latency_median_ms, latency_p99_ms, latency_max_ms : float
    lateness_median_ms, lateness_p99_ms, lateness_max_ms : float
    jitter_std_ms : float
        Standard deviation of the intervals between consecutive frames.
    jitter_max_ms : float
        Largest deviation of such an interval from the period.
    limiter : dict
        :meth:`LimiterReport.as_dict` of the limiter.
    exporter : dict
        :meth:`ExporterReport.as_dict` (bus errors, send timeouts...).
    interrupted : bool
        The run was stopped with Ctrl-C.
    mode_switches : int
        Head switches the predictor's mode switcher made (task-free streaming).
    """

    rate_hz: float
    ticks: int
    frames_sent: int
    deadline_misses: int
    skipped_ticks: int
    duration_s: float
    latency_median_ms: float
    latency_p99_ms: float
    latency_max_ms: float
    lateness_median_ms: float
    lateness_p99_ms: float
    lateness_max_ms: float
    jitter_std_ms: float
    jitter_max_ms: float
    limiter: dict = field(default_factory=dict)
    exporter: dict = field(default_factory=dict)
    interrupted: bool = False
    mode_switches: int = 0

    def as_dict(self):
        """Plain, JSON-serialisable ``dict``.

        Returns
        -------
        report : dict
        """
        return asdict(self)

    def __str__(self):
        lim, exp = self.limiter, self.exporter
        lines = [
            f"ticks {self.ticks} at {self.rate_hz:g} Hz over {self.duration_s:.2f} s"
            + (" (interrupted)" if self.interrupted else ""),
            f"frames sent        {self.frames_sent}",
            f"deadline misses    {self.deadline_misses} (skipped ticks {self.skipped_ticks})",
            f"latency            median {self.latency_median_ms:.3f} ms, "
            f"p99 {self.latency_p99_ms:.3f} ms, max {self.latency_max_ms:.3f} ms",
            f"jitter             std {self.jitter_std_ms:.3f} ms, max {self.jitter_max_ms:.3f} ms "
            f"(release lateness p99 {self.lateness_p99_ms:.3f} ms)",
            f"limiter            {lim.get('interventions', 0)} interventions: "
            f"clamped {lim.get('clamped')}, rate-limited {lim.get('rate_limited')}, "
            f"non-finite {lim.get('non_finite')}, watchdog {lim.get('watchdog')}",
            f"bus errors         {exp.get('bus_errors', 0)}, send timeouts "
            f"{exp.get('send_timeouts', 0)}, log errors {exp.get('log_errors', 0)}",
        ]
        if self.mode_switches:
            lines.append(f"mode switches      {self.mode_switches}")
        return "\n".join(lines)


def check_chain(predictor, limiter, exporter):
    """Check that predictor, limiter and exporter fit together before going live.

    Parameters
    ----------
    predictor : StreamingPredictor
        Its ``n_outputs_`` (when it has one) must equal the limiter's joints.
    limiter : SafetyLimiter
        Its range must lie inside the DBC range, its limits on the signal grid.
    exporter : CANExporter
        Its codec gives the signals, their range and resolution.

    Raises
    ------
    ValueError
        If the numbers of outputs, joints and signals differ; if the limiter
        range leaves the DBC range (encoding would fail mid-run); or if a
        limit is not a multiple of the signal resolution (the rounded value on
        the wire could then lie just outside the limit).

    Examples
    --------
    See :func:`run_stream`, which calls it before the first frame.
    """
    codec = exporter.codec
    n_out = getattr(predictor, "n_outputs_", limiter.n_joints)
    if not n_out == limiter.n_joints == len(codec.signals):
        raise ValueError(f"The predictor has {n_out} output(s), the limiter {limiter.n_joints} "
                         f"joint(s) and the exporter {len(codec.signals)} signal(s) "
                         f"{codec.signals}; they must match.")
    if np.any(limiter.lower < codec.lower) or np.any(limiter.upper > codec.upper):
        raise ValueError(f"Limiter range [{limiter.lower}, {limiter.upper}] leaves the DBC "
                         f"range [{codec.lower}, {codec.upper}] of {codec.signals}.")
    for name in ("lower", "upper"):
        steps = getattr(limiter, name) / codec.resolution
        if np.any(np.abs(steps - np.round(steps)) > 1e-6):
            raise ValueError(f"Limiter {name} {getattr(limiter, name)} is not a multiple of "
                             f"the signal resolution {codec.resolution}.")


def run_stream(predictor, limiter, exporter, samples, rate_hz, *, tasks=None, duration=None,
               clock=time.perf_counter, sleep=time.sleep, disable_gc=True):
    """Replay sensor samples at a fixed rate through predictor, limiter and exporter.

    Tick ``k`` is released at ``t0 + k / rate_hz`` (absolute deadlines from
    ``clock``, so sleep overshoot never accumulates into drift). Each tick
    feeds one sample to the predictor, limits the prediction, and sends one
    frame, also when the bus failed on the previous tick. A tick that
    overruns its period is a deadline miss; the periods already passed are
    skipped with their samples rather than sent in a burst, which would
    move the joint faster than ``max_rate`` in real time.

    When the run ends no more frames are sent; the device must treat the
    silence as a timeout (the rolling counter and its own watchdog). Every frame
    carries the predictor's mode (its ``mode_index`` and ``confidence``, for a
    predictor with more than one task) where the DBC has mode signals.

    Parameters
    ----------
    predictor : StreamingPredictor
    limiter : SafetyLimiter
    exporter : CANExporter
    samples : array-like of shape (n_samples, n_features) or iterable
        One raw sensor sample per tick; an item ``None`` means no sample
        arrived that tick (the limiter holds, then its watchdog acts).
    rate_hz : float
        Loop rate; should equal ``limiter.rate_hz``.
    tasks : label or sequence of labels, default=None
        Task for every tick (switching the predictor between ticks), or one
        label for the whole run; ``None`` keeps the predictor's task.
    duration : float, default=None
        Stop after this many seconds of ticks (default: all samples).
    clock : callable, default=time.perf_counter
    sleep : callable, default=time.sleep
    disable_gc : bool, default=True
        Pause Python's cyclic garbage collector during the run (its pauses
        are a main source of jitter); it is re-enabled afterwards.

    Returns
    -------
    report : StreamReport

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import TaskIncrementalRegressor
    >>> from skprospective.deploy import (
    ...     CANExporter, SafetyLimiter, StreamingPredictor, run_stream)
    >>> X = np.random.default_rng(0).normal(size=(200, 3))
    >>> est = TaskIncrementalRegressor(window=4, max_epochs=1, random_state=0).fit(X, X[:, 0])
    >>> limiter = SafetyLimiter(-20, 15, max_rate=300, rate_hz=500)
    >>> with CANExporter(signals=["AnkleAngle"], channel="doc-loop") as exporter:
    ...     report = run_stream(StreamingPredictor(est), limiter, exporter, X[:50], 500)
    >>> report.ticks + report.skipped_ticks, report.exporter["bus_errors"]
    (50, 0)
    """
    check_chain(predictor, limiter, exporter)
    if not math.isclose(rate_hz, limiter.rate_hz):
        raise ValueError(f"rate_hz={rate_hz} differs from the limiter's {limiter.rate_hz}; "
                         "its rate limit is per tick.")
    period = 1.0 / rate_hz
    n_max = len(samples) if hasattr(samples, "__len__") else None
    if duration is not None:
        n_max = int(round(duration * rate_hz)) if n_max is None else min(
            n_max, int(round(duration * rate_hz)))
    if n_max is None:
        raise ValueError("Pass duration= when samples has no length.")
    single_task = tasks is not None and (isinstance(tasks, str) or np.ndim(tasks) == 0)
    if single_task:
        predictor.set_task(tasks)

    releases = np.empty(n_max)
    wakes = np.empty(n_max)
    dones = np.empty(n_max)
    sent_flags = np.zeros(n_max, dtype=bool)
    misses = skipped = ticks = 0
    interrupted = False
    gc_was_enabled = gc.isenabled()
    if disable_gc:
        gc.collect()
        gc.disable()
    items = iter(samples)
    t0 = clock() + period  # one period of lead so the first tick is released on time
    k = 0
    try:
        for i in range(n_max):
            try:
                x = next(items)
            except StopIteration:
                break
            if i < k:  # sample of a skipped period: dropped, like a sensor reading never taken
                skipped += 1
                continue
            release = t0 + k * period
            remaining = release - clock()
            if remaining > 0:
                sleep(remaining)
            wake = clock()
            if tasks is not None and not single_task and tasks[i] != predictor.task:
                predictor.set_task(tasks[i])
            prediction = None if x is None else predictor.step(x)
            command = limiter.limit(prediction, now=wake)
            sent = exporter.send(command, mode=_mode_index(predictor),
                                 confidence=getattr(predictor, "confidence", None))
            done = clock()
            releases[ticks], wakes[ticks], dones[ticks], sent_flags[ticks] = (
                release, wake, done, sent)
            ticks += 1
            k += 1
            if done > release + period:
                misses += 1
                k = math.ceil((done - t0) / period)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if disable_gc and gc_was_enabled:
            gc.enable()
    switcher = getattr(predictor, "switcher", None) if getattr(predictor, "auto", False) else None
    return _report(rate_hz, releases[:ticks], wakes[:ticks], dones[:ticks],
                   sent_flags[:ticks], misses, skipped, limiter, exporter, interrupted,
                   0 if switcher is None else switcher.n_switches)


def _mode_index(predictor):
    """The head in command as the frame's ``ActiveMode``; None for a single-task model."""
    if len(getattr(predictor, "tasks_", ())) < 2:
        return None
    return getattr(predictor, "mode_index", None)


def _report(rate_hz, releases, wakes, dones, sent, misses, skipped, limiter, exporter,
            interrupted, mode_switches=0):
    ms = 1e3
    latency = (dones - wakes) * ms
    lateness = (wakes - releases) * ms
    intervals = np.diff(dones) * ms

    def stat(values, fn):
        return float(fn(values)) if len(values) else float("nan")

    return StreamReport(
        rate_hz=float(rate_hz),
        ticks=len(wakes),
        frames_sent=int(sent.sum()),
        deadline_misses=int(misses),
        skipped_ticks=int(skipped),
        duration_s=float(dones[-1] - releases[0]) if len(wakes) else 0.0,
        latency_median_ms=stat(latency, np.median),
        latency_p99_ms=stat(latency, lambda v: np.percentile(v, 99)),
        latency_max_ms=stat(latency, np.max),
        lateness_median_ms=stat(lateness, np.median),
        lateness_p99_ms=stat(lateness, lambda v: np.percentile(v, 99)),
        lateness_max_ms=stat(lateness, np.max),
        jitter_std_ms=stat(intervals, np.std),
        jitter_max_ms=stat(intervals, lambda v: np.max(np.abs(v - ms / rate_hz))),
        limiter=limiter.report().as_dict(),
        exporter=exporter.report().as_dict(),
        interrupted=interrupted,
        mode_switches=int(mode_switches),
    )
