"""Couplings: how a commanded joint angle changes the next sensor sample.

A coupling maps (the current sensor sample, the command just issued, the *recorded* next
sample, the recent deviations of the commands from the recorded angles) to the next sensor
sample a device would see. Every coupling offers

- ``next_sample(x, command, x_next, deviations, position=None)`` on float64 arrays of
  shapes ``(n, n_features)``, ``(n, n_outputs)``, ``(n, n_features)``,
  ``(n, memory, n_outputs)`` (newest last; zero before a rollout starts) and
  ``(n,)`` (the next sample's position in its trial, or None), in raw units;
- ``memory``: how many past deviations it needs.

:func:`skprospective.simulation.closed_loop` drives the estimator through one, and
prospective rehearsal can imagine with one (``Prospective(coupling=...)``).
"""

import numpy as np
import torch

from ..preprocessing import segment_starts
from ._sensitivity import angle_sensitivity, warn_if_ignored

__all__ = ["KinematicCoupling", "LearnedCoupling", "dynamics_transitions"]


class KinematicCoupling:
    """Device-side channels follow the commanded angle through the forward kinematics.

    The device channels of :func:`skprospective.datasets.residual_limb` (prosthetic
    foot or shank IMU angle and angular velocity, joint encoder) are recomputed from
    the commands: a command that differs from the recorded angle by ``d`` moves the
    device segment's angle by ``gain @ d`` one sample later, its causal
    Savitzky-Golay velocity accordingly, and the encoder by ``d``. Every other
    channel follows the recording.

    Limitation: the residual body (pelvis, thigh, the other leg, ...) does not react
    to the device. A person would adapt to a prosthesis that moves wrongly; this
    coupling only closes the loop through the device's own sensors, so it tests
    whether a model's errors compound through what the device measures of itself,
    not the human's response.

    Parameters
    ----------
    sensors : Bunch or DeviceSensors
        A :func:`~skprospective.datasets.residual_limb` result made with device
        sensors (its ``device``), or that ``device`` itself. The coupling works on
        the columns of that result's ``data``, in that order.

    Attributes
    ----------
    device : DeviceSensors
    memory : int
        Past command deviations needed (the velocity filter's length).
    n_features : int
    feature_names : tuple of str

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective.datasets import load_opencap_activities, residual_limb
    >>> gait = residual_limb(load_opencap_activities(tasks="coarse"), sensors="onboard")
    >>> coupling = KinematicCoupling(gait)
    >>> X, y = gait.data.to_numpy(), gait.target.to_numpy()[:, None]
    >>> deviations = np.zeros((1, coupling.memory, 1))
    >>> deviations[0, -1] = 5.0  # command 5 degrees above the recorded angle at sample 99
    >>> x_next = coupling.next_sample(X[99:100], y[99:100] + 5, X[100:101], deviations, [100])
    >>> gait.feature_names
    ['socket_shank_angle_r', 'socket_shank_angle_r_vel', 'encoder_ankle_angle_r', 'device_foot_angle_r', 'device_foot_angle_r_vel']
    >>> np.round(x_next[0] - X[100], 1).tolist()  # encoder and foot angle +5, a velocity kick
    [0.0, 0.0, 5.0, 5.0, 276.8]
    """

    def __init__(self, sensors):
        device = getattr(sensors, "device", sensors)
        if device is None or not hasattr(device, "gain"):
            raise ValueError("KinematicCoupling needs device-side sensors: pass the result of "
                             "residual_limb(..., device_sensors=True) or its .device")
        self.device = device

    @property
    def memory(self):
        return int(self.device.coefficients.shape[0])

    @property
    def n_features(self):
        return len(self.device.feature_names)

    @property
    def feature_names(self):
        return tuple(self.device.feature_names)

    def next_sample(self, x, command, x_next, deviations, position=None):
        """The recorded next sample with the device channels moved by the command deviations.

        Parameters
        ----------
        x : ndarray of shape (n, n_features)
            Current sample (unused: the kinematics need only the recording and the
            commands).
        command : ndarray of shape (n, n_outputs)
            Unused (the deviations carry it).
        x_next : ndarray of shape (n, n_features)
            Recorded next sample.
        deviations : ndarray of shape (n, m, n_outputs)
            Commands minus recorded angles, newest last (the newest is the command
            just issued); fewer than ``memory`` means the older ones were zero.
        position : array-like of shape (n,), default=None
            Position of the next sample in its trial (selects the filter's warm-up
            weights near a trial's start); None assumes the steady state.

        Returns
        -------
        x_next : ndarray of shape (n, n_features)
        """
        x_next = np.asarray(x_next, dtype=np.float64)
        deviations = np.asarray(deviations, dtype=np.float64)
        table = self.device.coefficients
        L = table.shape[0]
        newest_first = deviations[:, ::-1][:, :L]
        if newest_first.shape[1] < L:
            pad = np.zeros((len(x_next), L - newest_first.shape[1], newest_first.shape[2]))
            newest_first = np.concatenate([newest_first, pad], axis=1)
        if position is None:
            weights = np.broadcast_to(table[-1], (len(x_next), L))
        else:
            weights = table[np.minimum(np.asarray(position, dtype=np.int64), L - 1)]
        filtered = np.einsum("nl,nlo->no", weights, newest_first)
        return (x_next + newest_first[:, 0] @ self.device.gain.T
                + filtered @ self.device.velocity_gain.T)

    def __repr__(self):
        return (f"KinematicCoupling({self.device.scenario!r} sensors, "
                f"{len(self.device.channels)} device-side channels)")


class LearnedCoupling:
    """Any fitted dynamics model ``(x_k, y_k) -> x_{k+1}`` used as the coupling.

    The model sees the current (possibly closed-loop) sample and the command and
    predicts the next sample; the recording is not used. Because a model fitted on
    open-loop recordings often ignores the angle input, :meth:`sensitivity`
    measures how much the angle matters and warns when it barely does (then a
    closed loop through this model cannot show compounding errors).

    Parameters
    ----------
    model : object
        One of: a torch module called as ``model(x, y)`` (e.g.
        :class:`skprospective.nn.DynamicsModel`), a fitted scikit-learn regressor
        whose ``predict`` takes ``[x, y]`` side by side (see
        :func:`dynamics_transitions`), or a callable ``model(x, y)`` on arrays. It
        works in raw units on the estimator's input columns.
    tolerance : float, default=0.05
        See :func:`skprospective.simulation.angle_sensitivity`.

    Attributes
    ----------
    memory : int
        1 (the model sees only the newest command).
    sensitivity_ : DynamicsSensitivity
        Set by :meth:`sensitivity`.

    Examples
    --------
    >>> import warnings
    >>> import numpy as np
    >>> from sklearn.linear_model import Ridge
    >>> rng = np.random.default_rng(0)
    >>> y = np.cumsum(rng.normal(size=400))[:, None]
    >>> X = np.c_[np.r_[0.0, y[:-1, 0]], rng.normal(size=400)]  # channel 0 follows the angle
    >>> inputs, targets = dynamics_transitions(X, y)
    >>> uses = LearnedCoupling(Ridge().fit(inputs, targets))
    >>> uses.sensitivity(X, y).ignores_angle
    False
    >>> blind_model = Ridge().fit(X[:-1], X[1:])  # sees x_k only
    >>> blind = LearnedCoupling(lambda x, y: blind_model.predict(x))
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     blind.sensitivity(X, y).ignores_angle
    True
    >>> "barely responds" in str(caught[0].message)
    True
    """

    memory = 1

    def __init__(self, model, *, tolerance=0.05):
        self.model = model
        self.tolerance = tolerance

    def predict(self, x, command):
        """The model's next sample for ``x`` and ``command`` (float64 arrays).

        Parameters
        ----------
        x : array-like of shape (n, n_features)
            Current samples (raw units).
        command : array-like of shape (n,) or (n, n_outputs)
            Joint angles.

        Returns
        -------
        x_next : ndarray of shape (n, n_features)
            The model's next samples.
        """
        x = np.asarray(x, dtype=np.float64)
        command = np.asarray(command, dtype=np.float64).reshape(len(x), -1)
        model = self.model
        if isinstance(model, torch.nn.Module):
            with torch.no_grad():
                out = model(torch.as_tensor(x, dtype=torch.float32),
                            torch.as_tensor(command, dtype=torch.float32)).numpy()
        elif hasattr(model, "predict"):
            out = model.predict(np.hstack([x, command]))
        elif callable(model):
            out = model(x, command)
        else:
            raise TypeError("model must be a torch module, a fitted regressor with predict, "
                            f"or a callable; got {type(model).__name__}")
        out = np.asarray(out, dtype=np.float64).reshape(x.shape)
        return out

    def next_sample(self, x, command, x_next, deviations, position=None):
        """``model(x, command)``; the recorded next sample and the deviations are unused.

        Parameters
        ----------
        x : ndarray of shape (n, n_features)
            Current samples (raw units).
        command : ndarray of shape (n, n_outputs)
            The commands just issued.
        x_next : ndarray of shape (n, n_features)
            Recorded next samples.
        deviations : ndarray of shape (n, m, n_outputs)
            Commands minus recorded angles, newest last.
        position : array-like of shape (n,), default=None
            Position of the next sample in its trial.

        Returns
        -------
        x_next : ndarray of shape (n, n_features)
            The next samples the device would read.
        """
        return self.predict(x, command)

    def sensitivity(self, X, y, sequence=None):
        """How strongly the model responds to the angle on ``(X, y)``'s transitions.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
        sequence : array-like of shape (n_samples,), default=None
            Trial ids; no transition crosses a change.

        Returns
        -------
        sensitivity : DynamicsSensitivity
            Also stored as ``sensitivity_``. Warns (UserWarning) when the model
            ignores the angle.
        """
        inputs, x_next = dynamics_transitions(X, y, sequence)
        d = np.asarray(X).shape[1]
        self.sensitivity_ = angle_sensitivity(self.predict, inputs[:, :d], inputs[:, d:], x_next,
                                              tolerance=self.tolerance)
        warn_if_ignored(self.sensitivity_, "The learned coupling")
        return self.sensitivity_

    def __repr__(self):
        return f"LearnedCoupling({type(self.model).__name__})"


def dynamics_transitions(X, y, sequence=None):
    """Training pairs for a dynamics model: ``[x_k, y_k] -> x_{k+1}`` inside each trial.

    Parameters
    ----------
    X : array-like of shape (n_samples, n_features)
    y : array-like of shape (n_samples,) or (n_samples, n_outputs)
    sequence : array-like of shape (n_samples,), default=None

    Returns
    -------
    inputs : ndarray of shape (n_pairs, n_features + n_outputs)
    next_samples : ndarray of shape (n_pairs, n_features)

    Examples
    --------
    >>> import numpy as np
    >>> inputs, nxt = dynamics_transitions(np.arange(5.0)[:, None], np.zeros(5), [0, 0, 0, 1, 1])
    >>> inputs[:, 0].tolist(), nxt[:, 0].tolist()
    ([0.0, 1.0, 3.0], [1.0, 2.0, 4.0])
    """
    X = np.asarray(X, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64).reshape(len(X), -1)
    first = segment_starts(len(X), None if sequence is None else np.asarray(sequence))
    k = np.flatnonzero(first[1:] == first[:-1])
    return np.hstack([X[k], y[k]]), X[k + 1]
