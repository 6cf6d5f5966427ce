"""Safety limiter: the last gate between a model's prediction and a joint command."""

import time
from dataclasses import dataclass

import numpy as np

_ON_TIMEOUT = ("hold", "ramp")


@dataclass(frozen=True)
class LimiterReport:
    """How often :class:`SafetyLimiter` changed a command, per joint.

    Every count is the number of (step, joint) pairs in which that
    intervention happened; one step can count in several fields (a NaN
    prediction during a watchdog timeout counts as ``non_finite`` and
    ``watchdog``). The fields are also its attributes.

    Parameters
    ----------
    steps : int
        Number of calls to :meth:`SafetyLimiter.limit`.
    missing : int
        Steps called without a prediction (``command=None``).
    clamped : tuple of int
        The target was outside ``[lower, upper]`` and was clamped.
    rate_limited : tuple of int
        The change from the previous command exceeded ``max_rate / rate_hz``.
    non_finite : tuple of int
        The prediction was NaN or infinite; the last safe command was held.
    watchdog : tuple of int
        No finite prediction arrived within ``watchdog_timeout``; the command
        was held or ramped to ``neutral``.
    watchdog_trips : tuple of int
        Number of times the watchdog went from healthy to timed out.
    """

    steps: int
    missing: int
    clamped: tuple
    rate_limited: tuple
    non_finite: tuple
    watchdog: tuple
    watchdog_trips: tuple

    @property
    def interventions(self):
        """Total number of (step, joint) pairs in which the command was changed."""
        return int(sum(self.clamped) + sum(self.rate_limited) + sum(self.non_finite)
                   + sum(self.watchdog))

    def as_dict(self):
        """Plain ``dict`` (JSON-serialisable) of every counter plus ``interventions``.

        Returns
        -------
        report : dict
        """
        out = {
            "steps": self.steps,
            "missing": self.missing,
            "clamped": list(self.clamped),
            "rate_limited": list(self.rate_limited),
            "non_finite": list(self.non_finite),
            "watchdog": list(self.watchdog),
            "watchdog_trips": list(self.watchdog_trips),
        }
        out["interventions"] = self.interventions
        return out


def _per_joint(name, value, n_joints):
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] != n_joints):
        raise ValueError(f"{name} must be a scalar or have shape ({n_joints},), got {arr.shape}.")
    arr = np.broadcast_to(arr, (n_joints,)).copy()
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}.")
    return arr


def _as_float_array(command, n_joints):
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            return np.array(command, dtype=np.float64).reshape(-1)
    except OverflowError:
        # A Python int beyond float64 (e.g. 10**400) is as unusable as inf.
        return np.full(np.size(np.asarray(command, dtype=object)), np.nan)


class SafetyLimiter:
    """Clamp, rate-limit and watchdog joint commands so no unsafe value can pass.

    Each call to :meth:`limit` turns one prediction (one value per joint) into
    the command to send, in this order, per joint:

    1. A NaN or infinite prediction is replaced by the previous command (hold).
    2. If no finite prediction arrived for longer than ``watchdog_timeout``
       seconds, the target becomes the previous command (``on_timeout="hold"``)
       or ``neutral`` (``on_timeout="ramp"``).
    3. The target is clamped to ``[lower, upper]``.
    4. The change from the previous command is limited to
       ``max_rate / rate_hz`` (the per-step budget at the loop rate).

    The output is therefore always finite, inside ``[lower, upper]``, and
    within ``max_rate / rate_hz`` of the previous output (checked again in
    float64 after the arithmetic, so even rounding cannot break either bound).

    The first command is rate-limited from ``initial`` (default ``neutral``):
    a first prediction far from it ramps in at ``max_rate`` instead of
    jumping. Set ``initial`` to the joint's measured angle when it is known.

    Parameters
    ----------
    lower, upper : float or array-like of shape (n_joints,)
        Joint range in degrees. Scalars apply to every joint; the number of
        joints is the common length of the array-like parameters (1 if all
        are scalars).
    max_rate : float or array-like of shape (n_joints,)
        Largest allowed speed of the command in degrees per second.
    rate_hz : float
        Loop rate, i.e. how often :meth:`limit` is called.
    neutral : float or array-like of shape (n_joints,), default=None
        Safe resting angle used by ``on_timeout="ramp"``. ``None`` means 0
        clipped into ``[lower, upper]``.
    initial : float or array-like of shape (n_joints,), default=None
        Command the first step is rate-limited from, and the value held if the
        first predictions are not finite. ``None`` means ``neutral``.
    watchdog_timeout : float or None, default=None
        Seconds without a finite prediction after which the watchdog takes
        over. ``None`` disables the watchdog.
    on_timeout : {"hold", "ramp"}, default="hold"
        What the watchdog does: keep the last command, or move to ``neutral``
        at ``ramp_rate``.
    ramp_rate : float or array-like of shape (n_joints,), default=None
        Speed of the ramp to neutral in degrees per second; ``None`` means
        ``max_rate``. It never exceeds ``max_rate``.
    clock : callable, default=time.perf_counter
        Time source (seconds) for the watchdog when :meth:`limit` is called
        without ``now``.

    Attributes
    ----------
    n_joints : int
        Number of joints.
    max_step : ndarray of shape (n_joints,)
        Largest change per step, ``max_rate / rate_hz``.
    last_command : ndarray of shape (n_joints,)
        The previous output (``initial`` before the first step).

    Examples
    --------
    >>> from skprospective.deploy import SafetyLimiter
    >>> limiter = SafetyLimiter(lower=-10, upper=60, max_rate=200, rate_hz=100)
    >>> limiter.limit(5.0, now=0.0)          # at most 2 deg per step from neutral 0
    array([2.])
    >>> limiter.limit(float("nan"), now=0.01)  # NaN: hold the last safe command
    array([2.])
    >>> limiter.report().as_dict()["interventions"]
    2
    """

    def __init__(self, lower, upper, max_rate, rate_hz, *, neutral=None, initial=None,
                 watchdog_timeout=None, on_timeout="hold", ramp_rate=None,
                 clock=time.perf_counter):
        sizes = {np.size(v) for v in (lower, upper, max_rate, neutral, initial, ramp_rate)
                 if v is not None and np.ndim(v) > 0}
        if len(sizes) > 1:
            raise ValueError(f"Per-joint parameters have different lengths: {sorted(sizes)}.")
        n = sizes.pop() if sizes else 1
        self.n_joints = n
        self.lower = _per_joint("lower", lower, n)
        self.upper = _per_joint("upper", upper, n)
        if np.any(self.lower > self.upper):
            raise ValueError("lower must be <= upper for every joint.")
        self.max_rate = _per_joint("max_rate", max_rate, n)
        if np.any(self.max_rate < 0):
            raise ValueError("max_rate must be >= 0.")
        if not (np.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz must be a positive number, got {rate_hz}.")
        self.rate_hz = float(rate_hz)
        self.max_step = self.max_rate / self.rate_hz
        self.neutral = (np.clip(0.0, self.lower, self.upper) if neutral is None
                        else _per_joint("neutral", neutral, n))
        self.initial = self.neutral.copy() if initial is None else _per_joint("initial", initial, n)
        for name in ("neutral", "initial"):
            value = getattr(self, name)
            if np.any((value < self.lower) | (value > self.upper)):
                raise ValueError(f"{name} must lie inside [lower, upper], got {value}.")
        if watchdog_timeout is not None and not watchdog_timeout > 0:
            raise ValueError(f"watchdog_timeout must be > 0 or None, got {watchdog_timeout}.")
        self.watchdog_timeout = watchdog_timeout
        if on_timeout not in _ON_TIMEOUT:
            raise ValueError(f"on_timeout must be one of {_ON_TIMEOUT}, got {on_timeout!r}.")
        self.on_timeout = on_timeout
        ramp = self.max_rate if ramp_rate is None else _per_joint("ramp_rate", ramp_rate, n)
        # The ramp is a command like any other, so it obeys max_rate as well.
        self.ramp_step = np.minimum(ramp, self.max_rate) / self.rate_hz
        self.clock = clock
        self.reset()

    def reset(self, initial=None):
        """Forget the history: restart from ``initial`` and zero the counters.

        Parameters
        ----------
        initial : float or array-like of shape (n_joints,), default=None
            Angle(s) the next command is rate-limited from, inside ``[lower, upper]``
            (default: the constructor's ``initial``).

        Returns
        -------
        self : SafetyLimiter
        """
        if initial is not None:
            initial = _per_joint("initial", initial, self.n_joints)
            if np.any((initial < self.lower) | (initial > self.upper)):
                raise ValueError(f"initial must lie inside [lower, upper], got {initial}.")
            self.initial = initial
        self.last_command = self.initial.copy()
        self._last_valid = np.full(self.n_joints, np.nan)  # time of the last finite prediction
        self._timed_out = np.zeros(self.n_joints, dtype=bool)
        self._steps = 0
        self._missing = 0
        self._counts = {key: np.zeros(self.n_joints, dtype=np.int64) for key in
                        ("clamped", "rate_limited", "non_finite", "watchdog", "watchdog_trips")}
        return self

    def limit(self, command, now=None):
        """Turn one prediction into a safe command.

        Parameters
        ----------
        command : float, array-like of shape (n_joints,) or None
            The prediction for this step; any float is accepted (NaN, inf,
            huge). ``None`` means no prediction arrived this step.
        now : float, default=None
            Current time in seconds for the watchdog; ``None`` reads ``clock``.

        Returns
        -------
        safe : ndarray of shape (n_joints,)
            Finite command inside ``[lower, upper]`` and within ``max_step``
            of the previous one. A new array each call.
        """
        now = self.clock() if now is None else float(now)
        prev = self.last_command
        self._steps += 1
        if command is None:
            self._missing += 1
            target = prev.copy()
            finite = np.zeros(self.n_joints, dtype=bool)
        else:
            target = _as_float_array(command, self.n_joints)
            if target.shape != (self.n_joints,):
                raise ValueError(f"Expected {self.n_joints} command value(s), got {target.size}.")
            finite = np.isfinite(target)
            self._counts["non_finite"] += ~finite
            target[~finite] = prev[~finite]
        # The watchdog clock starts at the first step, not at construction.
        self._last_valid[finite | np.isnan(self._last_valid)] = now
        target = self._apply_watchdog(target, prev, now)

        clamped = np.clip(target, self.lower, self.upper)
        self._counts["clamped"] += clamped != target
        out = np.clip(clamped, prev - self.max_step, prev + self.max_step)
        self._counts["rate_limited"] += out != clamped
        out = self._enforce(out, prev)
        self.last_command = out
        return out.copy()

    def _apply_watchdog(self, target, prev, now):
        if self.watchdog_timeout is None:
            return target
        timed_out = (now - self._last_valid) > self.watchdog_timeout
        self._counts["watchdog_trips"] += timed_out & ~self._timed_out
        self._counts["watchdog"] += timed_out
        self._timed_out = timed_out
        if self.on_timeout == "hold":
            return np.where(timed_out, prev, target)
        ramp = np.clip(self.neutral, prev - self.ramp_step, prev + self.ramp_step)
        return np.where(timed_out, ramp, target)

    def _enforce(self, out, prev):
        # Last line of defence, checked on the actual float64 result: prev +- step
        # can round one ulp past the budget, so step back towards prev until both hold.
        out = np.clip(out, self.lower, self.upper)
        bad = np.abs(out - prev) > self.max_step
        while bad.any():
            out[bad] = np.nextafter(out[bad], prev[bad])
            bad = np.abs(out - prev) > self.max_step
        return out

    def report(self):
        """Counters of every intervention since construction or :meth:`reset`.

        Returns
        -------
        report : LimiterReport
        """
        counts = {key: tuple(int(c) for c in value) for key, value in self._counts.items()}
        return LimiterReport(steps=self._steps, missing=self._missing, **counts)
