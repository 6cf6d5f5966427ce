"""Mode decisions over time: dwell, hold while uncertain, and a rate-limited head switch."""

import math
import warnings

import numpy as np

__all__ = ["ModeSwitcher", "decide_modes"]


class ModeSwitcher:
    """Turn the mode recogniser's per-window probabilities into mode switches.

    A switch to another mode needs that mode to be the recogniser's most likely one, with a
    probability of at least ``threshold``, on every sample for ``dwell`` seconds; while
    the recogniser is uncertain the current mode is held. When the head changes, the
    commanded angle does not jump to the new head's output: the difference between the
    two heads at the switch is carried as an offset that shrinks by at most
    ``max_rate / sample_rate`` per sample, so the switch itself never moves the command
    faster than ``max_rate`` (the :class:`SafetyLimiter` still clamps whatever remains,
    but the switch does not rely on it).

    Parameters
    ----------
    labels : sequence
        The task labels, in the order of the probability columns (an estimator's
        ``tasks_``).
    sample_rate : float
        Samples per second of the stream.
    threshold : float, default=0.8
        Probability the new mode needs on every sample of the dwell time.
    dwell : float, default=0.1
        Seconds the new mode must stay above ``threshold`` before the switch; 0 switches
        on the first confident sample.
    max_rate : float, array-like of shape (n_outputs,) or None, default=None
        Largest change per second the switch may add to the command, in the angle's
        units (e.g. the limiter's ``max_rate``, per joint); None switches the head at
        once.
    initial : label or None, default=None
        The mode before the first sample; None takes the first sample's most likely mode.
    period : float or None, default=0.03
        Seconds between two runs of the recogniser (rounded to the nearest whole number
        of samples, at least one); None runs it on every sample. In between,
        :meth:`update` takes ``None`` and the last recognition's decision holds, so
        ``threshold`` and ``dwell`` stay in seconds, and a switch comes up to one period
        later. A switch then needs ``ceil(dwell_samples / period_samples)`` confident
        recognitions in a row: keep ``period`` at most half of ``dwell``, or a single
        wrong window can switch the head. :class:`StreamingPredictor` runs only the task
        heads on the samples in between (eager models, and ONNX artifacts when the
        ``onnx`` package is installed). The default, 30 ms, is what keeps the median
        streaming step of an ONNX artifact within 20 % of a fixed-task step (the
        recogniser's graph operations cost about a third of that step at 100 Hz), and
        it leaves the decisions nearly as at every sample
        (``benchmarks/task_free_latency/`` and ``benchmarks/task_free/`` measure both).
        Prosthesis intent recognisers commonly decide every few tens of milliseconds
        while the joint is commanded at the full rate.

    Attributes
    ----------
    mode : label or None
        The active mode (None before the first sample when ``initial`` is None).
        Settable (a hand-over); a label not in ``labels`` is a ``ValueError``.
    n_switches : int
        Switches made since the last :meth:`reset`.
    period_samples : int
        Samples from one run of the recogniser to the next (1 without ``period``).
    due : bool
        Whether the next sample is one the recogniser runs on.

    Examples
    --------
    >>> import numpy as np
    >>> switcher = ModeSwitcher(["walk", "stairs"], sample_rate=100, dwell=0.03, period=None)
    >>> proba = np.array([[0.9, 0.1]] * 2 + [[0.1, 0.9]] * 4)
    >>> [switcher.update(p) for p in proba]
    ['walk', 'walk', 'walk', 'walk', 'stairs', 'stairs']
    """

    def __init__(self, labels, sample_rate, *, threshold=0.8, dwell=0.1, max_rate=None,
                 initial=None, period=0.03):
        self.labels = list(labels)
        if len(self.labels) < 1:
            raise ValueError("labels must name at least one mode.")
        if not sample_rate > 0:
            raise ValueError(f"sample_rate must be positive, got {sample_rate}.")
        if not 0 < threshold <= 1:
            raise ValueError(f"threshold must be in (0, 1], got {threshold}.")
        if not dwell >= 0:
            raise ValueError(f"dwell must be >= 0 seconds, got {dwell}.")
        if max_rate is not None and not np.all(np.asarray(max_rate) > 0):
            raise ValueError(f"max_rate must be positive or None, got {max_rate}.")
        if period is not None and not (period > 0 and math.isfinite(period)):
            raise ValueError(f"period must be positive, finite seconds or None, got "
                             f"{period}.")
        if initial is not None and initial not in self.labels:
            raise ValueError(f"initial mode {initial!r} is not one of {self.labels}.")
        self.sample_rate = float(sample_rate)
        self.threshold = float(threshold)
        self.dwell = float(dwell)
        self.max_rate = max_rate
        self.initial = initial
        self.period = period
        self.period_samples = (1 if period is None else
                               max(1, math.floor(period * self.sample_rate + 0.5)))
        # The sample that completes the dwell time switches (at least that one sample).
        self.dwell_samples = max(1, math.ceil(self.dwell * self.sample_rate - 1e-9))
        if self.period_samples > 1 and self.dwell_samples > 1 \
                and -(-self.dwell_samples // self.period_samples) < 2:
            warnings.warn(f"dwell={dwell} s at period={period} s: a single recognition can "
                          "switch the mode; keep period at most half of dwell.",
                          UserWarning, stacklevel=2)
        self._shape = (len(self.labels),)
        self._max_step = None if max_rate is None else (
            np.asarray(max_rate, dtype=np.float64) / self.sample_rate)
        self.reset()

    def reset(self):
        """Forget the stream: back to ``initial``, no candidate, no offset.

        Returns
        -------
        self : ModeSwitcher
        """
        self.mode = self.initial
        self.n_switches = 0
        self._candidate = None
        self._count = 0
        self._offset = None  # the switch offset, only while it is non-zero
        self._switched = False
        self._held = None  # the last recognition's (most likely mode's index, its probability)
        self._tick = 0  # samples since the reset
        return self

    @property
    def due(self):
        """Whether the next sample is one the recogniser runs on (every ``period``)."""
        return self._tick % self.period_samples == 0

    def update(self, proba):
        """Take one sample's task probabilities; return the mode to use for it.

        Parameters
        ----------
        proba : array-like of shape (n_modes,) or None
            The recogniser's probabilities, in the order of ``labels``; None holds the
            last ones (a sample between two runs of the recogniser, see ``period``).

        Returns
        -------
        mode : label
            The active mode after this sample.
        """
        # Called once per control tick: plain Python floats and the mode's index, no
        # temporary arrays.
        self._switched = False
        self._tick += 1
        if proba is None:
            if self._held is None:
                raise ValueError("update(None) holds the last probabilities, but there are "
                                 "none yet: pass the first sample's.")
            index, top = self._held
        else:
            if type(proba) is not np.ndarray or proba.shape != self._shape:
                proba = np.asarray(proba)
                if proba.shape != self._shape:
                    proba = proba.ravel()
                    if proba.shape != self._shape:
                        raise ValueError(f"Expected {len(self.labels)} probabilities, got "
                                         f"shape {proba.shape}.")
            values = proba.tolist()
            if math.isfinite(sum(values)):  # NaN or inf anywhere: no evidence
                top = max(values)
                index = values.index(top)  # the first of equal maxima, as argmax
            else:
                index, top = -1, None
            self._held = (index, top)  # what the samples until the next recognition reuse
        if index < 0:
            self._candidate, self._count = None, 0  # hold the mode
            return self._mode
        if self._index is None:
            self._index, self._mode = index, self.labels[index]
            return self._mode
        if index == self._index or top < self.threshold:
            self._candidate, self._count = None, 0
            return self._mode
        self._count = self._count + 1 if index == self._candidate else 1
        self._candidate = index
        if self._count >= self.dwell_samples:
            self._index, self._mode = index, self.labels[index]
            self._candidate, self._count = None, 0
            self.n_switches += 1
            self._switched = True
        return self._mode

    @property
    def mode(self):
        """The active mode (None before the first sample when ``initial`` is None)."""
        return self._mode

    @mode.setter
    def mode(self, value):
        if value is None:
            self._index = self._mode = None
            return
        try:
            self._index = self.labels.index(value)
        except ValueError:
            raise ValueError(f"mode {value!r} is not one of {self.labels}.") from None
        self._mode = self.labels[self._index]

    @property
    def mode_index(self):
        """Position of ``mode`` in ``labels`` (None before the first sample)."""
        return self._index

    def step(self, proba, head_outputs):
        """Update the mode and return the command: the active head, the switch smoothed.

        Parameters
        ----------
        proba : array-like of shape (n_modes,) or None
            The recogniser's probabilities for this sample; None holds the last ones.
        head_outputs : array-like of shape (n_modes,) or (n_modes, n_outputs)
            Every head's prediction for this sample, in the order of ``labels``.

        Returns
        -------
        mode : label or None
            The active mode (None while no sample has had finite probabilities and
            there is no ``initial`` mode; the command is then NaN, which a
            :class:`SafetyLimiter` holds).
        command : ndarray of shape (n_outputs,)
            The active head's output plus what is left of the switch offset (a new
            float64 array).
        """
        mode, command = self._command(proba, head_outputs)
        return mode, np.array(command, dtype=np.float64)

    def _command(self, proba, head_outputs):
        """:meth:`step`, the command a view of ``head_outputs`` while no switch offset is
        left (what a streaming step reads at once, before the buffer changes)."""
        outputs = head_outputs if type(head_outputs) is np.ndarray else np.asarray(head_outputs)
        if outputs.ndim == 1:
            outputs = outputs[:, None]
        before = self._index
        mode = self.update(proba)
        if mode is None:  # no finite probabilities yet: no head to command (NaN: hold)
            return None, np.full(outputs.shape[1], np.nan)
        current = outputs[self._index]
        if self._switched:
            self._offset = self._switch_offset(outputs[before] if before is not None
                                               else None, current)
        if self._offset is None:
            return mode, current
        offset = self._offset
        self._offset = np.sign(offset) * np.maximum(np.abs(offset) - self._max_step, 0)
        if not self._offset.any():
            self._offset = None
            return mode, current
        return mode, current + self._offset

    def _switch_offset(self, old_head, current):
        """The offset a switch starts from: where the command was (the old head plus what
        was left of the last offset) minus the new head; None without ``max_rate``, or when
        it is not finite (a NaN or infinite head output would otherwise make every later
        command NaN: the new head commands alone)."""
        if old_head is None or self.max_rate is None:
            return None
        offset = old_head.astype(np.float64) - current
        if self._offset is not None:
            offset = offset + self._offset
        return offset if np.isfinite(offset).all() else None


def decide_modes(proba, labels, sample_rate, *, threshold=0.8, dwell=0.1, initial=None,
                 period=0.03):
    """The batch equivalent of :class:`ModeSwitcher`: the active mode of every sample.

    Parameters
    ----------
    proba : array-like of shape (n_samples, n_modes)
        The recogniser's probabilities (e.g. ``predict_task_proba``), in time order.
    labels : sequence
        The task labels of the columns.
    sample_rate : float
        Samples per second.
    threshold : float, default=0.8
        See :class:`ModeSwitcher`.
    dwell : float, default=0.1
        Seconds; see :class:`ModeSwitcher`.
    initial : label or None, default=None
        See :class:`ModeSwitcher`.
    period : float or None, default=0.03
        Seconds; see :class:`ModeSwitcher` (None: every row). Only the rows of the samples
        the recogniser runs on are read (the first, then every ``period``), as in a stream.

    Returns
    -------
    modes : ndarray of shape (n_samples,), dtype object
        The mode in force at each sample.

    Examples
    --------
    >>> import numpy as np
    >>> proba = np.array([[0.9, 0.1], [0.2, 0.8], [0.9, 0.1], [0.1, 0.9], [0.1, 0.9]])
    >>> decide_modes(proba, ["walk", "stairs"], sample_rate=100, dwell=0.02,
    ...              period=None).tolist()  # every row
    ['walk', 'walk', 'walk', 'walk', 'stairs']

    The defaults: the recogniser read every 30 ms (rows 0, 3, 6, ...), a switch after
    0.1 s (10 rows) of confident recognitions. Each row six times over: stairs from row
    18 on, so the switch comes at row 27, the tenth of them.

    >>> modes = decide_modes(np.repeat(proba, 6, axis=0), ["walk", "stairs"], sample_rate=100)
    >>> int(np.flatnonzero(modes == "stairs")[0])
    27
    """
    switcher = ModeSwitcher(labels, sample_rate, threshold=threshold, dwell=dwell,
                            initial=initial, period=period)
    proba = np.asarray(proba, dtype=float)
    if proba.ndim != 2 or proba.shape[1] != len(switcher.labels):
        raise ValueError(f"proba must have shape (n_samples, {len(switcher.labels)}), got "
                         f"{proba.shape}.")
    every = switcher.period_samples
    return np.array([switcher.update(row if i % every == 0 else None)
                     for i, row in enumerate(proba)], dtype=object)
