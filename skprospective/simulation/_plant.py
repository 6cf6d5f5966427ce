"""An evaluation plant that differs from the one the imagination assumes."""

import numpy as np

from ._couplings import KinematicCoupling

__all__ = ["MismatchedPlant"]


class MismatchedPlant:
    """The kinematic plant with the errors a real device adds, for closed-loop evaluation.

    Prospective rehearsal imagines with a nominal model of the device (the
    :class:`KinematicCoupling` or a learned one). A real device differs from it; this plant
    adds, on the device-side channels of a :func:`~skprospective.datasets.residual_limb`
    scenario:

    - ``gain``: the joint moves ``gain`` times the commanded deviation (transmission or
      segment-model error; 1 is nominal);
    - ``offset``: a constant mounting offset (degrees) on every device *angle* channel
      (the IMU on the prosthetic segment is not aligned with the segment);
    - ``bias``: a constant bias on every device channel (IMU and encoder drift, in the
      channel's unit);
    - ``noise``: white Gaussian sensor noise of this sd on every device channel;
    - ``delay``: the joint follows the command issued ``delay`` samples later than the
      nominal plant's one sample (actuation delay);
    - ``lag``: a first-order actuator lag, time constant ``lag`` seconds: the joint's
      deviation follows ``a[k] = a[k-1] + α (d[k] - a[k-1])``, ``α = dt / (lag + dt)``.

    Delay and lag act on the commands' deviations from the recorded angle (the plant the
    recording came from is the nominal one): a perfect predictor still sees the offset,
    bias and noise, and its zero deviations stay zero; a predictor's errors reach the
    device later and smoothed. The residual body follows the recording, as in
    :class:`KinematicCoupling`.

    Parameters
    ----------
    sensors : Bunch or DeviceSensors
        As for :class:`KinematicCoupling`.
    gain, offset, bias, noise : float, default=1.0, 0.0, 0.0, 0.0
    delay : int, default=0
        Extra samples of actuation delay (0 is the nominal one-sample response).
    lag : float, default=0.0
        Actuator time constant in seconds (0: none).
    random_state : int or None, default=0
        Seeds the sensor noise (a rollout of the same plant draws new noise each call).

    Attributes
    ----------
    nominal : KinematicCoupling
    memory : int
        Past deviations needed: the nominal plant's, plus the delay and the lag's tail.
    angle_channels, device_channels : ndarray of int
        Column indices of the device angle channels and of every device-side channel.

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective.datasets import load_opencap_activities, residual_limb
    >>> gait = residual_limb(load_opencap_activities(tasks="coarse"), sensors="onboard")
    >>> plant = MismatchedPlant(gait, offset=2.0)
    >>> X = gait.data.to_numpy()
    >>> none = np.zeros((1, plant.memory, 1))
    >>> moved = plant.next_sample(X[99:100], None, X[100:101], none, [100]) - X[100]
    >>> np.round(moved[0], 3).tolist()  # the device angles read 2 degrees off, nothing else
    [0.0, 0.0, 0.0, 2.0, 0.0]
    """

    def __init__(self, sensors, *, gain=1.0, offset=0.0, bias=0.0, noise=0.0, delay=0,
                 lag=0.0, random_state=0):
        self.nominal = KinematicCoupling(sensors)
        device = self.nominal.device
        if int(delay) < 0 or lag < 0 or noise < 0:
            raise ValueError("delay, lag and noise must be >= 0")
        self.gain, self.offset, self.bias, self.noise = gain, offset, bias, noise
        self.delay, self.lag = int(delay), float(lag)
        self.random_state = random_state
        self._rng = np.random.default_rng(random_state)
        moved = (np.abs(device.gain).sum(1) > 0) | (np.abs(device.velocity_gain).sum(1) > 0)
        self.device_channels = np.flatnonzero(moved)
        self.angle_channels = np.flatnonzero(
            moved & np.array([not n.endswith("_vel") and not n.startswith("encoder")
                              for n in device.feature_names]))
        dt = 1.0 / device.sampling_rate
        self._alpha = 1.0 if self.lag == 0 else dt / (self.lag + dt)
        # The lag's impulse response, truncated where it has decayed below 1 %.
        self._tail = 1 if self._alpha == 1.0 else int(np.ceil(np.log(0.01) /
                                                              np.log(1 - self._alpha))) + 1
        self.memory = self.nominal.memory + self.delay + self._tail - 1

    @property
    def n_features(self):
        return self.nominal.n_features

    @property
    def feature_names(self):
        return self.nominal.feature_names

    def actuated(self, deviations):
        """The joint's deviations from the recording, newest last, after delay and lag.

        Parameters
        ----------
        deviations : ndarray of shape (n, m, n_outputs)
            Commanded deviations, newest last.

        Returns
        -------
        actuated : ndarray of shape (n, m, n_outputs)
        """
        d = np.asarray(deviations, dtype=np.float64)
        if self.delay:
            d = np.concatenate([np.zeros_like(d[:, :self.delay]), d[:, :-self.delay]], axis=1)
        if self._alpha < 1.0:
            out = np.zeros_like(d)
            state = np.zeros_like(d[:, 0])
            for j in range(d.shape[1]):
                state = state + self._alpha * (d[:, j] - state)
                out[:, j] = state
            d = out
        return self.gain * d

    def next_sample(self, x, command, x_next, deviations, position=None):
        """The next sample a mismatched device would read.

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
        x_next = self.nominal.next_sample(x, command, x_next, self.actuated(deviations),
                                          position)
        cols = self.device_channels
        x_next[:, self.angle_channels] += self.offset
        x_next[:, cols] += self.bias
        if self.noise:
            x_next[:, cols] += self._rng.normal(0.0, self.noise, size=(len(x_next), len(cols)))
        return x_next

    def __repr__(self):
        return (f"MismatchedPlant(gain={self.gain}, offset={self.offset}, bias={self.bias}, "
                f"noise={self.noise}, delay={self.delay}, lag={self.lag})")
