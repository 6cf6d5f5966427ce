"""A coupling learned from recordings: how the device's own channels follow the command.

The paper's dynamics model ``g(x_k, y_k)`` is an MLP of the whole sample and the angle. On
open-loop recordings the angle is almost a function of the sample (R² ≈ 0.997 on the
OpenCap activities), so ``g`` can fit the data while ignoring the angle, and its imagined
samples then do not follow the predictor's errors. :class:`StructuredCoupling` makes the
command pathway explicit instead: the user declares which input channels sit on the device
(they respond to the command: a joint encoder, an IMU on the prosthetic segment), and the
coupling learns, by least squares on the recorded transitions, how each of them depends on
the last ``command_lags`` commanded angles beside the rest of the body. The coefficients on
the angles are identified by the part of the angle that the body does not explain (the
Frisch-Waugh-Lovell view of a linear regression), which an MLP trained by gradient descent
barely sees.
"""

import numpy as np
from sklearn.exceptions import NotFittedError

from ..preprocessing import segment_starts

__all__ = ["StructuredCoupling"]


class StructuredCoupling:
    """Device-side channels respond linearly to the recent commands; the body follows the recording.

    For a declared device channel ``i`` the coupling fits, on recorded transitions,

    ``x[k+1, i] = a_i · [x_body[k+1], x_body[k]] + Σ_{l<L} J[i, l] · y[k-l] + b_i``

    (ridge regression with a small ``alpha``), where ``x_body`` are the other channels.
    In a rollout a command that differs from the recorded angle by ``d`` moves channel
    ``i`` one sample later by ``Σ_l J[i, l] d[k-l]``; every other channel follows the
    recording. This is the form of :class:`KinematicCoupling`, with the gains learned
    instead of derived from the plant's equations.

    What it assumes: the device channels are declared; their response to the command is
    linear and does not change with the state (a constant ``J``, true for joint encoders
    and for segment angles by sagittal kinematics, and for their filtered velocities); the
    rest of the body does not react to the device (as for :class:`KinematicCoupling`); the
    recorded angle is not an exact function of the body's channels (otherwise ``J`` is
    not identified).

    Parameters
    ----------
    device_channels : list of str or int
        The device-side input columns (names of the ``X`` columns given to :meth:`fit`,
        or indices).
    command_lags : int, default=11
        How many recent commands a device channel may depend on (its memory ``L``); the
        velocity channels of :func:`~skprospective.datasets.residual_limb` filter the last
        ``window_length`` samples (11 at 100 Hz, 7 at 50 Hz).
    alpha : float, default=1e-6
        Ridge penalty, relative to each regressor's variance.

    Attributes
    ----------
    gain_ : ndarray of shape (n_device, command_lags, n_outputs)
        ``J``: the response of each device channel to each recent command (newest first).
    device_index_ : ndarray of int
        Column index of each device channel.
    n_features : int
        Number of input columns.
    feature_names : tuple of str or None
        The columns' names, when :meth:`fit` saw them.
    r2_ : ndarray of shape (n_device,)
        In-sample R² of each device channel's regression.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> body = np.cumsum(rng.normal(size=(2000, 2)), axis=0)
    >>> angle = body @ [0.5, -0.2] + 0.1 * rng.normal(size=2000)  # mostly explained by the body
    >>> encoder = np.r_[angle[0], angle[:-1]]                      # follows the last command
    >>> X = np.c_[body, encoder]
    >>> coupling = StructuredCoupling([2], command_lags=2).fit(X, angle)
    >>> np.round(coupling.gain_[0, :, 0], 2).tolist()  # d encoder[k+1] / d y[k], d y[k-1]
    [1.0, -0.0]
    >>> deviations = np.array([[[0.0], [5.0]]])  # the newest command is 5 above the recording
    >>> moved = coupling.next_sample(X[10:11], angle[10:11] + 5, X[11:12], deviations)
    >>> round(float(moved[0, 2] - X[11, 2]), 1)
    5.0
    """

    def __init__(self, device_channels, *, command_lags=11, alpha=1e-6):
        self.device_channels = device_channels
        self.command_lags = command_lags
        self.alpha = alpha

    @property
    def memory(self):
        return int(self.command_lags)

    def fit(self, X, y, sequence=None):
        """Learn the device channels' response to the commands from recorded transitions.

        Parameters
        ----------
        X : array-like or DataFrame of shape (n_samples, n_features)
            Recorded, time-ordered input samples (raw units).
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            The recorded joint angles (the commands of the recording).
        sequence : array-like of shape (n_samples,), default=None
            Trial ids; no transition or lag crosses a change.

        Returns
        -------
        self : StructuredCoupling
            The fitted coupling.
        """
        names = list(X.columns) if hasattr(X, "columns") else None
        X = np.asarray(X, dtype=np.float64)
        Y = np.asarray(y, dtype=np.float64).reshape(len(X), -1)
        if len(Y) != len(X):
            raise ValueError(f"X has {len(X)} samples but y has {len(Y)}.")
        if int(self.command_lags) < 1:
            raise ValueError(f"command_lags must be >= 1, got {self.command_lags}.")
        index = self._index(names, X.shape[1])
        body = np.setdiff1d(np.arange(X.shape[1]), index)
        first = segment_starts(len(X), None if sequence is None else np.asarray(sequence))
        L = int(self.command_lags)
        # k and k + 1 in one trial, with all L lags inside it too: near a trial's start the
        # device's filters run on a shorter history, which a constant J does not describe.
        k = np.flatnonzero(np.r_[first[1:] == first[:-1], False]
                           & (np.arange(len(X)) - first >= L - 1))
        if len(k) < 2 * (2 * len(body) + L * Y.shape[1] + 1):
            raise ValueError(f"too few transitions ({len(k)}) to fit the coupling.")
        lags = np.stack([Y[k - lag] for lag in range(L)], axis=1)  # y[k - lag], newest first
        design = np.hstack([X[k + 1][:, body], X[k][:, body], lags.reshape(len(k), -1)])
        mean, scale = design.mean(0), design.std(0)
        scale = np.where(scale > 1e-12, scale, 1.0)
        Z = np.hstack([(design - mean) / scale, np.ones((len(k), 1))])
        target = X[k + 1][:, index]
        penalty = self.alpha * len(k) * np.eye(Z.shape[1])
        penalty[-1, -1] = 0.0
        coef = np.linalg.solve(Z.T @ Z + penalty, Z.T @ target)
        n_body = 2 * len(body)
        angle_coef = coef[n_body:-1] / scale[n_body:, None]  # back to raw units of y
        self.gain_ = angle_coef.reshape(L, Y.shape[1], len(index)).transpose(2, 0, 1)
        fitted = Z @ coef
        resid = ((target - fitted) ** 2).sum(0)
        total = ((target - target.mean(0)) ** 2).sum(0)
        self.r2_ = 1.0 - resid / np.where(total > 0, total, 1.0)
        self.device_index_ = index
        self.n_features = X.shape[1]
        self.feature_names = None if names is None else tuple(names)
        return self

    def _index(self, names, n_features):
        index = []
        for channel in self.device_channels:
            if isinstance(channel, str):
                if names is None or channel not in names:
                    raise ValueError(f"device channel {channel!r} is not a column of X"
                                     + ("" if names is None else f" {names}"))
                index.append(names.index(channel))
            else:
                if not 0 <= int(channel) < n_features:
                    raise ValueError(f"device channel index {channel} out of range")
                index.append(int(channel))
        if not index:
            raise ValueError("device_channels is empty: declare at least one device channel.")
        return np.asarray(index)

    def next_sample(self, x, command, x_next, deviations, position=None):
        """The recorded next sample with the device channels moved by the learned gains.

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
        if not hasattr(self, "gain_"):
            raise NotFittedError("This StructuredCoupling is not fitted yet: call fit(X, y) "
                                 "on recordings first.")
        x_next = np.array(x_next, dtype=np.float64)
        deviations = np.asarray(deviations, dtype=np.float64)
        L = self.gain_.shape[1]
        newest_first = deviations[:, ::-1][:, :L]
        if newest_first.shape[1] < L:
            pad = np.zeros((len(x_next), L - newest_first.shape[1], newest_first.shape[2]))
            newest_first = np.concatenate([newest_first, pad], axis=1)
        x_next[:, self.device_index_] += np.einsum("ilo,nlo->ni", self.gain_, newest_first)
        return x_next

    def __repr__(self):
        return (f"StructuredCoupling({list(self.device_channels)!r}, "
                f"command_lags={self.command_lags})")
