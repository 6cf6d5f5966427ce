"""Closed-loop evaluation: the estimator's own predictions drive its next inputs."""

from dataclasses import dataclass

import numpy as np
import pandas as pd
import torch
from sklearn.utils import check_random_state

from ..metrics import r2, rmse
from ..preprocessing import causal_window_indices, segment_starts

__all__ = ["ClosedLoopResult", "closed_loop"]


@dataclass(frozen=True, eq=False)
class ClosedLoopResult:
    """Result of :func:`closed_loop`: rollouts, their errors and the open-loop reference.

    Closed-loop and open-loop numbers are computed on the same segments and steps;
    open loop means every window is the recorded one.

    Parameters
    ----------
    r2, rmse : float
        Over every step of every rollout (:func:`skprospective.metrics.r2`, ``rmse``).
    open_loop_r2, open_loop_rmse : float
    error_by_step, open_loop_error_by_step : ndarray of shape (horizon,)
        RMSE over the segments at each rollout step (step 0 is the same in both).
    divergence_steps, open_loop_divergence_steps : ndarray of shape (n_segments,)
        First step whose absolute error exceeds ``divergence_threshold`` (for any
        output); ``horizon`` when it never does.
    divergence_threshold : ndarray of shape (n_outputs,)
    starts : ndarray of shape (n_segments,)
        Index (into ``X``) of each rollout's first step.
    targets, predictions, open_loop_predictions : ndarray of shape (n_segments, horizon, n_outputs)
    inputs : ndarray of shape (n_segments, horizon, n_features)
        The sensor sample of each closed-loop step (step 0 is recorded).
    coupling_sensitivity : DynamicsSensitivity or None
        The coupling's response to the angle on the evaluation data, when it reports one.

    Examples
    --------
    See :func:`closed_loop`.
    """

    r2: float
    rmse: float
    open_loop_r2: float
    open_loop_rmse: float
    error_by_step: np.ndarray
    open_loop_error_by_step: np.ndarray
    divergence_steps: np.ndarray
    open_loop_divergence_steps: np.ndarray
    divergence_threshold: np.ndarray
    starts: np.ndarray
    targets: np.ndarray
    predictions: np.ndarray
    open_loop_predictions: np.ndarray
    inputs: np.ndarray
    coupling_sensitivity: object = None

    @property
    def horizon(self):
        return self.targets.shape[1]

    def summary(self):
        """Headline numbers as a plain dict (for tables and JSON).

        Returns
        -------
        summary : dict
            R², RMSE, divergence and sizes of the run.
        """
        h = self.horizon
        return {
            "r2": self.r2,
            "rmse": self.rmse,
            "open_loop_r2": self.open_loop_r2,
            "open_loop_rmse": self.open_loop_rmse,
            "divergence_steps": float(np.mean(self.divergence_steps)),
            "diverged_fraction": float(np.mean(self.divergence_steps < h)),
            "open_loop_divergence_steps": float(np.mean(self.open_loop_divergence_steps)),
            "final_step_rmse": float(self.error_by_step[-1]),
            "n_segments": int(len(self.starts)),
            "horizon": int(h),
        }


def closed_loop(estimator, X, y, coupling, *, task=None, sequence=None, horizon=50,
                n_segments=20, random_state=None, divergence_threshold=None,
                command_limits=None, window=None):
    """Roll the estimator in closed loop: each prediction shapes the next sensor sample.

    ``n_segments`` rollouts of ``horizon`` steps start at random steps of the
    recording (each stays inside one trial). Step 0 predicts from the recorded
    window; at each later step the previous prediction is fed, as the command, through
    ``coupling`` (with the recorded next sample) to form the next sensor sample, which
    enters the window. All segments advance together: one forward pass per step (per
    task head), after one batch of all the open-loop windows. The open-loop predictions of the same steps, from recorded windows,
    come with the result.

    Parameters
    ----------
    estimator : fitted estimator or callable
        A :class:`~skprospective.TaskIncrementalRegressor` (or anything with
        ``inference_module(task)`` and ``window``), or a callable
        ``predict(windows, index) -> (n, n_outputs)`` taking raw windows ``(n,
        window, n_features)`` and the index in ``X`` of each window's step (so an
        oracle can return ``y[index]``); a callable needs ``window``.
    X : array-like of shape (n_samples, n_features)
        Time-ordered raw sensor samples, columns as the estimator was fitted on.
    y : array-like of shape (n_samples,) or (n_samples, n_outputs)
        Recorded joint angles.
    coupling : object
        :class:`~skprospective.simulation.KinematicCoupling`,
        :class:`~skprospective.simulation.LearnedCoupling` or anything with
        ``next_sample`` and ``memory``.
    task : label or array-like of shape (n_samples,), default=None
        Head to use (per sample: the head of each rollout's first step; a rollout
        never crosses a change of task).
    sequence : array-like of shape (n_samples,), default=None
        Trial ids (as for the estimator's windows and the device sensors' filters).
    horizon : int, default=50
        Steps per rollout.
    n_segments : int, default=20
        Rollouts (at most the number of valid starts; drawn without replacement).
    random_state : int, RandomState instance or None, default=None
        Seeds the choice of starts.
    divergence_threshold : float or array-like of shape (n_outputs,), default=None
        Absolute error (target units) above which a rollout counts as diverged;
        None is half the standard deviation of ``y`` (the same for every model).
    command_limits : (lower, upper), default=None
        The device's range of motion (scalars or per output): every prediction,
        open- and closed-loop, is clamped to it before the device executes it (as
        :class:`skprospective.deploy.SafetyLimiter` would), and the clamped
        command is what is scored. None: no limits, so an unstable loop can run
        away without bound.
    window : int, default=None
        Window length for a callable ``estimator``.

    Returns
    -------
    result : ClosedLoopResult

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective.datasets import load_opencap_activities, residual_limb
    >>> from skprospective.simulation import KinematicCoupling
    >>> gait = residual_limb(load_opencap_activities(tasks="coarse"), sensors="onboard")
    >>> X, y = gait.data.to_numpy(), gait.target.to_numpy()
    >>> oracle = lambda windows, index: y[index][:, None]  # a perfect predictor
    >>> result = closed_loop(oracle, X, y, KinematicCoupling(gait), sequence=gait.sequence,
    ...                      horizon=30, n_segments=10, random_state=0, window=16)
    >>> bool(np.array_equal(result.inputs, X[result.starts[:, None] + np.arange(30)]))
    True
    >>> result.r2, result.summary()["diverged_fraction"]
    (1.0, 0.0)
    >>> lagging = lambda windows, index: windows[:, -1, [2]]  # repeat the encoder reading
    >>> lag = closed_loop(lagging, X, y, KinematicCoupling(gait), sequence=gait.sequence,
    ...                   horizon=30, n_segments=10, random_state=0, window=16)
    >>> bool(lag.open_loop_r2 > 0.9), bool(lag.r2 < lag.open_loop_r2)
    (True, True)
    """
    columns = list(X.columns) if isinstance(X, pd.DataFrame) else None
    X = np.asarray(X, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    Y = y.reshape(len(y), -1)
    n, d = X.shape
    if len(Y) != n:
        raise ValueError(f"X has {n} samples but y has {len(Y)}")
    _check_coupling(coupling, d, columns)
    if int(horizon) < 1 or int(n_segments) < 1:
        raise ValueError("horizon and n_segments must be positive")
    horizon = int(horizon)
    sequence = None if sequence is None else np.asarray(sequence)
    if sequence is not None and sequence.shape != (n,):
        raise ValueError(f"sequence must have shape ({n},), got {sequence.shape}")
    labels = _task_labels(task, n)

    if callable(estimator) and not hasattr(estimator, "inference_module"):
        if window is None:
            raise ValueError("a callable estimator needs window=")
        predict = _callable_predictor(estimator)
    else:
        window = int(estimator.window)
        predict = _estimator_predictor(estimator, labels)
    if command_limits is not None:
        lower, upper = (np.asarray(v, dtype=np.float64) for v in command_limits)
        if np.any(lower > upper):
            raise ValueError("command_limits must be (lower, upper) with lower <= upper")
        unlimited = predict
        predict = lambda *args: np.clip(unlimited(*args), lower, upper)  # noqa: E731

    first = segment_starts(n, sequence)
    run = np.cumsum(np.r_[True, (first[1:] != first[:-1]) | (labels[1:] != labels[:-1])])
    run_last = n - 1 - segment_starts(n, run[::-1])[::-1]
    valid = np.flatnonzero(run_last - np.arange(n) >= horizon - 1)
    if valid.size == 0:
        raise ValueError(f"no trial holds a rollout of horizon={horizon} steps")
    rng = check_random_state(random_state)
    starts = np.sort(rng.choice(valid, size=min(int(n_segments), valid.size), replace=False))

    windows_of = causal_window_indices(n, window, sequence)
    steps = starts[:, None] + np.arange(horizon)[None, :]  # (S, H)
    S = len(starts)
    targets = Y[steps]
    seg_labels = labels[starts]

    # Open loop: recorded windows of every step, in one batch.
    open_pred = predict(X[windows_of[steps.ravel()]], np.repeat(seg_labels, horizon),
                        steps.ravel()).reshape(S, horizon, -1)

    memory = int(getattr(coupling, "memory", 1))
    current = X[windows_of[starts]]  # (S, window, d)
    inputs = np.empty((S, horizon, d))
    inputs[:, 0] = X[starts]
    pred = np.empty_like(targets)
    deviations = np.zeros((S, memory, Y.shape[1]))
    for h in range(horizon):
        index = starts + h
        # Step 0's window is the recorded one: its prediction is the open-loop one.
        pred[:, h] = open_pred[:, 0] if h == 0 else predict(current, seg_labels, index)
        if h == horizon - 1:
            break
        deviations = np.concatenate([deviations[:, 1:], (pred[:, h] - Y[index])[:, None]], 1)
        x_hat = np.asarray(coupling.next_sample(
            current[:, -1], pred[:, h], X[index + 1], deviations, index + 1 - first[index + 1]),
            dtype=np.float64)
        inputs[:, h + 1] = x_hat
        current = np.concatenate([current[:, 1:], x_hat[:, None]], axis=1)

    if divergence_threshold is None:
        threshold = 0.5 * Y.std(axis=0)
    else:
        threshold = np.broadcast_to(np.asarray(divergence_threshold, dtype=np.float64),
                                    (Y.shape[1],)).copy()
    sensitivity = None
    if callable(getattr(coupling, "sensitivity", None)):
        sensitivity = coupling.sensitivity(X, Y, sequence)

    flat = (lambda a: a.reshape(-1, a.shape[-1]))  # noqa: E731
    return ClosedLoopResult(
        r2=r2(flat(targets), flat(pred)),
        rmse=rmse(flat(targets), flat(pred)),
        open_loop_r2=r2(flat(targets), flat(open_pred)),
        open_loop_rmse=rmse(flat(targets), flat(open_pred)),
        error_by_step=np.array([rmse(targets[:, h], pred[:, h]) for h in range(horizon)]),
        open_loop_error_by_step=np.array(
            [rmse(targets[:, h], open_pred[:, h]) for h in range(horizon)]),
        divergence_steps=_divergence(np.abs(pred - targets), threshold),
        open_loop_divergence_steps=_divergence(np.abs(open_pred - targets), threshold),
        divergence_threshold=threshold,
        starts=starts,
        targets=targets,
        predictions=pred,
        open_loop_predictions=open_pred,
        inputs=inputs,
        coupling_sensitivity=sensitivity,
    )


def _check_coupling(coupling, n_features, columns):
    if not callable(getattr(coupling, "next_sample", None)):
        raise TypeError("coupling must have a next_sample(x, command, x_next, deviations, "
                        "position) method")
    expected = getattr(coupling, "n_features", None)
    if expected is not None and expected != n_features:
        raise ValueError(f"the coupling describes {expected} input columns, X has {n_features}")
    names = getattr(coupling, "feature_names", None)
    if columns is not None and names is not None and tuple(columns) != tuple(names):
        raise ValueError("X's columns differ from the coupling's (residual_limb data columns, "
                         "in order)")


def _task_labels(task, n):
    if task is None or np.ndim(task) == 0:
        return np.full(n, task, dtype=object)
    labels = np.asarray(task, dtype=object)
    if labels.shape != (n,):
        raise ValueError(f"task must be a label or have shape ({n},), got {labels.shape}")
    return labels


def _callable_predictor(function):
    def predict(windows, labels, index):
        out = np.asarray(function(windows, index), dtype=np.float64)
        return out.reshape(len(windows), -1)
    return predict


def _estimator_predictor(estimator, labels):
    modules = {}

    def predict(windows, seg_labels, index):
        out = None
        for label in dict.fromkeys(seg_labels):
            if label not in modules:
                modules[label] = estimator.inference_module(label)
            rows = seg_labels == label
            with torch.inference_mode():
                part = modules[label](torch.as_tensor(windows[rows], dtype=torch.float32))
            part = part.numpy().astype(np.float64)
            if out is None:
                out = np.empty((len(windows), part.shape[1]))
            out[rows] = part
        return out
    return predict


def _divergence(errors, threshold):
    above = (errors > threshold).any(axis=2)  # (S, H)
    first = np.argmax(above, axis=1)
    return np.where(above.any(axis=1), first, errors.shape[1])
