"""Sagittal-plane forward kinematics of the leg: the sensors a device carries on its own segments.

Sign conventions (OpenSim coordinates of the LaiUhlrich2022 / Rajagopal full-body model that
the bundled OpenCap data was solved with). The ground frame has X forward, Y up and Z to the
subject's right; every sagittal coordinate is a rotation about +Z of the child body relative
to its parent, positive counter-clockwise when seen from the subject's right side:

- ``pelvis_tilt``: pelvis relative to the ground;
- ``hip_flexion_<s>``: thigh relative to the pelvis, positive = flexion (knee forward);
- ``knee_angle_<s>``: positive = flexion, which turns the shank *backwards* (clockwise seen
  from the right), so it enters with a minus sign;
- ``ankle_angle_<s>``: positive = dorsiflexion (toes up), same sense as the hip.

A segment's sagittal angle is the sum along the chain::

    thigh = pelvis_tilt + hip_flexion
    shank = thigh - knee_angle
    foot  = shank + ankle_angle

(thigh and shank measured from the downward vertical, positive = distal end forward; the
foot from its neutral, roughly horizontal, pose, positive = toes up). The same equations
hold for both sides. Out-of-plane coordinates (pelvis list and rotation, hip adduction and
rotation) are ignored: this is a planar approximation.

How the signs were checked against the bundled recordings: during squats and sit-to-stand
both feet stay flat on the floor while hip, knee and ankle move by 10-38 degrees (standard
deviation), so the correct combination must give a nearly constant foot angle. Of the 8 sign
combinations of (pelvis_tilt, knee_angle, ankle_angle) around ``+hip_flexion``, the one
above gives a foot angle with a standard deviation of 2.3-3.8 degrees on the right leg
(2.4-6.2 on the left); every other combination gives 10 degrees or more. In level walking
the foot angle computed this way stays within 1.5 degrees of zero through mid-stance
(foot flat) while the shank rotates by about 30 degrees, is positive (toes up) at heel
strike and strongly negative after push-off; in sitting the thigh angle is about 88
degrees (horizontal). ``tests/datasets/test_residual.py`` repeats the squat check.
"""

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import savgol_coeffs

#: Leg segments below the pelvis, each with the OpenSim coordinate that moves it and the
#: sign with which that coordinate enters the segment's sagittal angle.
CHAIN = (("thigh", "hip_flexion", 1.0), ("shank", "knee_angle", -1.0), ("foot", "ankle_angle", 1.0))
ROOT = "pelvis_tilt"
#: The segment a socket is worn on (the last one the amputee keeps) at each level.
RESIDUAL_SEGMENT = {"transtibial": "shank", "transfemoral": "thigh"}
SCENARIOS = ("full", "onboard")


def joint_name(segment, side):
    """OpenSim coordinate that rotates ``segment`` relative to its parent, e.g. ``knee_angle_r``."""
    joint = {seg: j for seg, j, _ in CHAIN}[segment]
    return f"{joint}_{side}"


def segment_angle(frame, segment, side):
    """Sagittal angle of ``segment`` from recorded OpenSim coordinates (see module notes).

    Parameters
    ----------
    frame : DataFrame or mapping of name -> array
        Holds ``pelvis_tilt`` and the coordinates of the chain down to ``segment``.
    segment : {"pelvis", "thigh", "shank", "foot"}
    side : {"r", "l"}

    Returns
    -------
    angle : ndarray of shape (n_samples,), degrees

    Examples
    --------
    >>> import numpy as np
    >>> frame = {"pelvis_tilt": np.array([2.0]), "hip_flexion_r": np.array([30.0]),
    ...          "knee_angle_r": np.array([50.0]), "ankle_angle_r": np.array([10.0])}
    >>> [float(segment_angle(frame, s, "r")[0]) for s in ("thigh", "shank", "foot")]
    [32.0, -18.0, -8.0]
    """
    angle = np.asarray(frame[ROOT], dtype=np.float64).copy()
    for seg, joint, sign in CHAIN:
        if segment == "pelvis":
            break
        angle = angle + sign * np.asarray(frame[f"{joint}_{side}"], dtype=np.float64)
        if seg == segment:
            break
    return angle


def sg_table(window_length, polyorder, sampling_rate):
    """Causal Savitzky-Golay first-derivative weights by position in the trial.

    Row ``p`` holds the weights (newest sample first) that
    :func:`skprospective.datasets._signal.savgol_derivative` applies at the ``p``-th sample
    of a trial (``p < window_length - 1``: the warm-up fits over the samples seen so far);
    the last row is the steady-state filter.
    """
    table = np.zeros((window_length, window_length))
    delta = 1.0 / sampling_rate
    for p in range(window_length):
        n = p + 1
        if p == window_length - 1:
            w = savgol_coeffs(window_length, polyorder, deriv=1, delta=delta,
                              pos=window_length - 1, use="dot")
        else:
            w = savgol_coeffs(n, min(polyorder, p), deriv=1, delta=delta, pos=p, use="dot")
        table[p, :n] = w[::-1]
    return table


@dataclass(frozen=True, eq=False)
class DeviceSensors:
    """Device-side channels of a :func:`residual_limb` scenario, and how they follow the commands.

    A sample ``m`` of a device channel depends on the command issued one sample earlier
    (the device needs a sample to move): with ``c[m] = y[m - 1]`` the commanded joint
    angles (``c`` at a trial's first sample is that sample's recorded angle),

    - angle channels: ``x[m, i] = recorded part + gain[i] @ c[m]``;
    - their angular velocities (causal Savitzky-Golay, the same filter as
      :func:`residual_limb`): ``x[m, i] = recorded part + velocity_gain[i] @ (sum_j
      coefficients[p, j] * c[m - j])`` with ``p`` the sample's position in its trial;
    - joint encoders: ``x[m, i] = c[m]`` (a row of ``gain``).

    Every other channel follows the recording. :class:`skprospective.simulation.KinematicCoupling`
    uses exactly these arrays, so a closed loop fed the recorded angles reproduces the data.
    The parameters are kept as attributes of the same names.

    Parameters
    ----------
    scenario : {"full", "onboard"}
        The sensor scenario of :func:`residual_limb` (``sensors=``).
    side : {"r", "l"}
        The amputated side.
    feature_names, target_names : tuple of str
        Names of the input columns and of the commanded joint angles.
    channels : dict of str -> str
        Each device-side channel and what it measures.
    gain : ndarray of shape (n_features, n_outputs)
        ``d x[m] / d c[m]`` of the angle and encoder channels (zero rows elsewhere).
    velocity_gain : ndarray of shape (n_features, n_outputs)
        Gain of the commanded angles' derivative in the velocity channels.
    coefficients : ndarray of shape (window_length, window_length)
        Causal Savitzky-Golay first-derivative weights, row = position in the trial
        (clipped to the last row), newest sample first.
    sampling_rate : float
        Samples per second.
    window_length, polyorder : int
        The Savitzky-Golay filter's length and polynomial order.
    delay : int, default=1
        Samples between a command and the sensor reading that reflects it (always 1).
    notes : tuple of str, default=()
        Remarks on the scenario (e.g. segments that are rigid to their parent).

    Examples
    --------
    >>> from skprospective.datasets import load_opencap_activities, residual_limb
    >>> gait = residual_limb(load_opencap_activities(tasks="coarse"), sensors="onboard")
    >>> sorted(gait.device.channels)
    ['device_foot_angle_r', 'device_foot_angle_r_vel', 'encoder_ankle_angle_r', 'socket_shank_angle_r', 'socket_shank_angle_r_vel']
    >>> gait.device.gain[gait.feature_names.index("device_foot_angle_r")]
    array([1.])
    """

    scenario: str
    side: str
    feature_names: tuple
    target_names: tuple
    channels: dict
    gain: np.ndarray
    velocity_gain: np.ndarray
    coefficients: np.ndarray
    sampling_rate: float
    window_length: int
    polyorder: int
    delay: int = 1
    notes: tuple = field(default=())


def device_segments(level, side, targets):
    """Device segments with an IMU and the gain of each commanded target in their angle.

    A segment below the amputation gets an IMU when the joint right above it is commanded
    (a target); a segment behind an uncommanded joint is rigid to its parent and would
    duplicate its IMU.
    """
    residual = RESIDUAL_SEGMENT[level]
    below = [seg for seg, _, _ in CHAIN][[s for s, _, _ in CHAIN].index(residual) + 1:]
    gains = np.zeros(len(targets))
    out = []
    for seg in below:
        joint = joint_name(seg, side)
        sign = {s: g for s, _, g in CHAIN}[seg]
        if joint in targets:
            gains = gains.copy()
            gains[targets.index(joint)] = sign
            out.append((seg, gains))
    return out


def check_device_targets(targets, level, side, columns):
    """Raise unless the targets are sagittal chain joints and the residual chain is recorded."""
    chain_joints = {joint_name(seg, side) for seg, _, _ in CHAIN}
    odd = [t for t in targets if t not in chain_joints]
    if odd:
        raise ValueError(
            f"device_sensors needs targets among the sagittal chain joints "
            f"{sorted(chain_joints)} (OpenSim coordinates); got {odd}"
        )
    residual = RESIDUAL_SEGMENT[level]
    needed = [ROOT]
    for seg, joint, _ in CHAIN:
        needed.append(f"{joint}_{side}")
        if seg == residual:
            break
    missing = [c for c in needed if c not in columns]
    if missing:
        raise ValueError(
            f"device_sensors needs the OpenSim coordinates {needed} of the residual chain; "
            f"missing {missing}"
        )
    if not device_segments(level, side, list(targets)):
        raise ValueError(f"no device segment is moved by the targets {list(targets)}")


def commanded(y, bounds, delay=1):
    """``c[m] = y[m - delay]`` within each trial; a trial's first samples hold its first angle."""
    c = np.empty_like(y)
    for a, b in bounds:
        shift = min(delay, b - a)
        c[a:a + shift] = y[a]
        c[a + shift:b] = y[a:b - shift]
    return c
