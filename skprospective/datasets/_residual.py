"""Residual-limb scenario: the inputs a prosthesis at an amputation level could sense."""

import numpy as np
import pandas as pd
from sklearn.utils import Bunch

from ._base import as_names
from ._channels import MISSING, is_translation, leg_segment, lost_to_amputation, side
from ._kinematics import (
    RESIDUAL_SEGMENT,
    SCENARIOS,
    DeviceSensors,
    check_device_targets,
    commanded,
    device_segments,
    segment_angle,
    sg_table,
)
from ._signal import (
    default_window,
    resample_ratio,
    resample_trials,
    savgol_derivative,
    trial_bounds,
)


def residual_limb(frame, *, target="ankle_angle_r", level="transtibial", derivatives=True,
                  resample_to=None, causal=True, window_length=None, polyorder=3,
                  translations=False, sequence=None, task=None, sampling_rate=None,
                  device_sensors=None, sensors="full"):
    """Inputs and target for a device that replaces the limb below an amputation.

    A transtibial (below-knee) device has lost the foot, so no channel of the
    amputated side's foot or toes (ankle, subtalar, MTP, foot and toe bones)
    may be an input; a transfemoral (above-knee) device has also lost the
    shank (knee angle, ``knee_angle_*_beta``, calf bones). Everything else the
    recording holds (the other leg, the residual thigh/shank, pelvis, trunk,
    arms) stays. Angular velocities and accelerations of the kept channels are
    then added, trial by trial, and the result can be resampled.

    With ``device_sensors=True`` the channels a real device measures on its *own*
    segments are added: the sagittal angle and angular velocity of the prosthetic
    foot (ankle device) or shank (knee device; and foot when the ankle is a target
    too), by sagittal forward kinematics from the recorded residual segments and the
    commanded joint angle (``thigh = pelvis_tilt + hip_flexion``, ``shank = thigh -
    knee_angle``, ``foot = shank + ankle_angle``; the conventions and how they were
    checked are in the source of ``skprospective.datasets._kinematics`` and in
    the closed-loop guide). The device needs one
    sample to move, so a device channel at sample ``m`` follows the angle at ``m -
    1`` (the previous command), never the target at ``m``. These channels are what
    closes the loop: in a closed-loop rollout they follow the model's own
    predictions (:class:`skprospective.simulation.KinematicCoupling`).

    Parameters
    ----------
    frame : Bunch or DataFrame
        A loader's output (its ``data`` and ``target`` are put back together
        and split again), or a DataFrame of channels such as
        :func:`read_opensim_storage` returns.
    target : str or list of str, default="ankle_angle_r"
        Joint angle(s) the device must produce, all on the amputated side and
        all on a segment the ``level`` removes.
    level : {"transtibial", "transfemoral"}, default="transtibial"
    derivatives : bool, default=True
        Add ``<channel>_vel`` and ``<channel>_acc``, the first and second time
        derivatives (deg/s, deg/s² for angles) by a Savitzky-Golay filter at
        the recording's rate, computed within each trial.
    resample_to : float, default=None
        Resample every trial (inputs, derivatives and target) to this rate in
        Hz with :func:`scipy.signal.resample_poly`, after the derivatives.
    causal : bool, default=True
        Fit each derivative's polynomial to the current and past samples only,
        as a device running in real time must; the first ``window_length - 1``
        samples of a trial use the shorter history available. ``False`` uses
        the centred :func:`scipy.signal.savgol_filter`, which looks
        ``window_length // 2`` samples ahead (offline analysis only).
    window_length : int, default=None
        Savitzky-Golay window in samples; ``None`` is the odd number nearest
        to 0.1 s at the recording's rate (11 at 100 Hz, 7 at 60 Hz).
    polyorder : int, default=3
    translations : bool, default=False
        Keep lab-frame translations (``pelvis_tx``, BVH ``*position``) as
        inputs. A body-worn device cannot measure them, and in short trials
        they reveal where in the trial a sample is.
    sequence, task : array-like of shape (n_samples,), default=None
        Trial ids and task labels when ``frame`` is a DataFrame (a Bunch
        brings its own). ``None`` means one trial and no task labels.
    sampling_rate : float, default=None
        Rate of a DataFrame ``frame``; ``None`` reads
        ``frame.attrs["sampling_rate"]``.
    device_sensors : bool, default=None
        Add the device-side channels ``device_<segment>_angle_<side>`` and their
        ``_vel`` (deg, deg/s; velocities by the causal Savitzky-Golay filter at the
        output rate, computed after resampling). Needs OpenSim coordinates
        (``pelvis_tilt``, ``hip_flexion_<s>``, ``knee_angle_<s>``), targets among
        ``knee_angle_<s>`` / ``ankle_angle_<s>``, a known rate and ``causal=True``.
        The filter window is ``window_length`` when the rate is kept, and the
        0.1 s default at the new rate after resampling. ``None`` means ``True`` for
        ``sensors="onboard"`` and ``False`` otherwise.
    sensors : {"full", "onboard"}, default="full"
        Which channels are inputs.

        - ``"full"``: every channel of the residual body (as without device
          sensors), plus the device-side channels when ``device_sensors``.
        - ``"onboard"``: only what the prosthesis carries itself: a socket IMU on
          the residual segment (``socket_<segment>_angle_<side>`` and ``_vel``, the
          shank below the knee, the thigh above it), the joint encoder of each target
          (``encoder_<target>``, reading back the last commanded angle) and the
          device-side IMU channels. ``derivatives`` and ``translations`` do not
          apply.

    Returns
    -------
    bunch : :class:`~sklearn.utils.Bunch`
        ``data`` (kept channels, then their ``_vel`` and ``_acc``),
        ``target`` (Series for one name, DataFrame for a list), ``task``,
        ``sequence``, ``subject``, ``time``, ``feature_names``,
        ``target_names``, ``task_names``, ``sampling_rate``, ``DESCR`` (the
        source's card with this scenario prepended), plus ``level``,
        ``side``, ``removed`` (the channels left out, with the reason),
        ``sensors`` and ``device`` (a
        :class:`~skprospective.datasets.DeviceSensors` describing the device-side
        channels, or None without them).

    Raises
    ------
    ValueError
        If the level is unknown, a target is missing, has no side, or is not
        on a segment the level removes (a transtibial amputee keeps the knee),
        or a rate is needed but unknown.

    Examples
    --------
    >>> from skprospective.datasets import load_opencap_activities, residual_limb
    >>> gait = load_opencap_activities(tasks="coarse")
    >>> below_knee = residual_limb(gait, target="ankle_angle_r", level="transtibial")
    >>> sorted(below_knee.removed)
    ['ankle_angle_r', 'mtp_angle_r', 'pelvis_tx', 'pelvis_ty', 'pelvis_tz', 'subtalar_angle_r']
    >>> "knee_angle_r" in below_knee.feature_names, "knee_angle_r_vel" in below_knee.feature_names
    (True, True)
    >>> above_knee = residual_limb(gait, level="transfemoral", derivatives=False, resample_to=50)
    >>> "knee_angle_r_beta" in above_knee.feature_names, above_knee.sampling_rate
    (False, 50.0)

    Device-side sensors, with the full residual body or onboard sensing only:

    >>> full = residual_limb(gait, device_sensors=True)
    >>> full.feature_names[-2:]
    ['device_foot_angle_r', 'device_foot_angle_r_vel']
    >>> residual_limb(gait, sensors="onboard").feature_names
    ['socket_shank_angle_r', 'socket_shank_angle_r_vel', 'encoder_ankle_angle_r', 'device_foot_angle_r', 'device_foot_angle_r_vel']
    """
    if level not in MISSING:
        raise ValueError(f"level must be one of {sorted(MISSING)}, got {level!r}")
    if sensors not in SCENARIOS:
        raise ValueError(f"sensors must be one of {list(SCENARIOS)}, got {sensors!r}")
    if device_sensors is None:
        device_sensors = sensors == "onboard"
    if sensors == "onboard" and not device_sensors:
        raise ValueError("sensors='onboard' consists of device-side channels; "
                         "leave device_sensors=None or pass True")
    full, meta = _unpack(frame, sequence=sequence, task=task, sampling_rate=sampling_rate)
    names = as_names(target)
    amputated = _amputated_side(names, full.columns, level)
    if device_sensors:
        check_device_targets(names, level, amputated, full.columns)
        if not causal:
            raise ValueError("device-side channels are causal (a centred filter would read the "
                             "commanded angles ahead); pass causal=True")

    removed = {}
    for column in full.columns:
        if column in names:
            removed[column] = "target"
        elif lost_to_amputation(column, amputated_side=amputated, level=level):
            removed[column] = f"needs a segment lost at the {level} level"
        elif is_translation(column) and not translations:
            removed[column] = "lab-frame translation, not body-worn"
    if sensors == "onboard":
        for column in full.columns:
            removed.setdefault(column, "not sensed onboard (sensors='onboard')")
    kept = [c for c in full.columns if c not in removed]

    rate = meta["sampling_rate"]
    if device_sensors:
        rate = _need_rate(rate, "device-side sensors")
    n = len(full)
    bounds = trial_bounds(n, meta["sequence"])
    blocks = [full[kept].to_numpy(dtype=np.float64)]
    features = list(kept)
    if derivatives and sensors == "full":
        rate = _need_rate(rate, "derivatives")
        window = window_length if window_length is not None else default_window(rate, polyorder)
        for deriv, suffix in ((1, "_vel"), (2, "_acc")):
            blocks.append(savgol_derivative(
                blocks[0], deriv=deriv, sampling_rate=rate, bounds=bounds,
                window_length=window, polyorder=polyorder, causal=causal,
            ))
            features += [c + suffix for c in kept]
    inputs = np.hstack(blocks)
    outputs = full[names].to_numpy(dtype=np.float64)
    # The residual segment's recorded sagittal angle, resampled with everything else.
    residual = (segment_angle(full, RESIDUAL_SEGMENT[level], amputated)[:, None]
                if device_sensors else np.empty((n, 0)))
    per_sample = {k: meta[k] for k in ("task", "sequence", "subject")}
    time = meta["time"]

    if resample_to is not None:
        rate = _need_rate(rate, "resampling")
        up, down = resample_ratio(rate, resample_to)
        both, new_bounds = resample_trials(np.hstack([inputs, outputs, residual]), bounds, up, down)
        widths = np.cumsum([inputs.shape[1], outputs.shape[1]])
        inputs, outputs, residual = np.split(both, widths, axis=1)
        per_sample = {k: _stretch(v, bounds, new_bounds) for k, v in per_sample.items()}
        time = np.concatenate([
            time[a] + np.arange(b2 - a2) * down / (rate * up)
            for (a, _), (a2, b2) in zip(bounds, new_bounds)
        ])
        rate = rate * up / down
        bounds = new_bounds

    device = None
    if device_sensors:
        window = window_length if window_length is not None and resample_to is None else (
            default_window(rate, polyorder))
        extra, extra_names, spec = _device_channels(
            residual[:, 0], outputs, bounds, names, level, amputated, sensors, rate, window,
            polyorder,
        )
        # The device arrays cover every input column; recorded channels have zero gain.
        for key in ("gain", "velocity_gain"):
            spec[key] = np.vstack([np.zeros((inputs.shape[1], len(names))), spec[key]])
        inputs = np.hstack([inputs, extra])
        features += extra_names
        device = DeviceSensors(feature_names=tuple(features), target_names=tuple(names), **spec)

    data = pd.DataFrame(inputs, columns=features)
    target_frame = pd.DataFrame(outputs, columns=names)
    task_labels = per_sample["task"]
    return Bunch(
        data=data,
        target=target_frame[names[0]] if isinstance(target, str) else target_frame,
        task=task_labels,
        sequence=per_sample["sequence"],
        subject=per_sample["subject"],
        time=time,
        feature_names=features,
        target_names=names,
        task_names=None if task_labels is None else list(dict.fromkeys(task_labels)),
        sampling_rate=rate,
        DESCR=_scenario(level, amputated, names, derivatives and sensors == "full", causal,
                        resample_to, device) + meta["DESCR"],
        level=level,
        side=amputated,
        removed=removed,
        sensors=sensors,
        device=device,
    )


def _device_channels(residual, outputs, bounds, names, level, side, sensors, rate, window,
                     polyorder):
    """Device-side channel block, names and the :class:`DeviceSensors` arrays (all but names)."""
    command = commanded(outputs, bounds)
    n_out = len(names)
    columns, labels, gains, velocity_gains, channels = [], [], [], [], {}
    zero = np.zeros(n_out)

    def add(name, values, gain, velocity_gain, what):
        columns.append(values)
        labels.append(name)
        gains.append(gain)
        velocity_gains.append(velocity_gain)
        channels[name] = what

    def with_velocity(name, angle, gain, what):
        add(name, angle, gain, zero, what + " sagittal angle (deg)")
        velocity = savgol_derivative(angle[:, None], deriv=1, sampling_rate=rate, bounds=bounds,
                                     window_length=window, polyorder=polyorder, causal=True)[:, 0]
        add(name + "_vel", velocity, zero, gain, what + " angular velocity (deg/s)")

    segment = RESIDUAL_SEGMENT[level]
    if sensors == "onboard":
        with_velocity(f"socket_{segment}_angle_{side}", residual, zero,
                      f"socket IMU on the residual {segment}:")
        for j, name in enumerate(names):
            add(f"encoder_{name}", command[:, j], np.eye(n_out)[j], zero,
                f"joint encoder: the last commanded {name} (deg)")
    for device_segment, gain in device_segments(level, side, list(names)):
        with_velocity(f"device_{device_segment}_angle_{side}", residual + command @ gain, gain,
                      f"device IMU on the prosthetic {device_segment}:")
    spec = {
        "scenario": sensors,
        "side": side,
        "channels": channels,
        "sampling_rate": float(rate),
        "window_length": int(window),
        "polyorder": int(polyorder),
        "coefficients": sg_table(window, polyorder, rate),
        "gain": np.array(gains),
        "velocity_gain": np.array(velocity_gains),
    }
    return np.column_stack(columns), labels, spec


def _unpack(frame, *, sequence, task, sampling_rate):
    """Full channel table and per-sample metadata from a loader Bunch or a DataFrame."""
    if isinstance(frame, Bunch):
        if sequence is not None or task is not None or sampling_rate is not None:
            raise ValueError("sequence, task and sampling_rate come from the Bunch; leave them None")
        full = pd.concat([frame.data, pd.DataFrame(frame.target)], axis=1)
        meta = {k: frame.get(k) for k in ("task", "sequence", "subject", "time", "sampling_rate")}
        meta["DESCR"] = frame.get("DESCR", "")
    elif isinstance(frame, pd.DataFrame):
        full = frame.reset_index(drop=True)
        rate = sampling_rate if sampling_rate is not None else frame.attrs.get("sampling_rate")
        index = frame.index
        time = index.to_numpy(dtype=np.float64) if pd.api.types.is_numeric_dtype(index) else None
        if "time" in full.columns:  # a time column is the clock, never an input
            time = full.pop("time").to_numpy(dtype=np.float64)
        meta = {"task": task, "sequence": sequence, "subject": None, "time": time,
                "sampling_rate": rate, "DESCR": ""}
    else:
        raise TypeError(f"frame must be a loader Bunch or a DataFrame, got {type(frame).__name__}")
    n = len(full)
    for key in ("task", "sequence", "subject"):
        if meta[key] is not None:
            meta[key] = np.asarray(meta[key], dtype=object)
            if meta[key].shape != (n,):
                raise ValueError(f"{key} must have shape ({n},), got {meta[key].shape}")
    if meta["time"] is None:
        rate = meta["sampling_rate"]
        meta["time"] = np.arange(n) / rate if rate else np.arange(n, dtype=np.float64)
    if full.columns.duplicated().any():
        raise ValueError("channel names must be unique")
    return full, meta


def _amputated_side(names, columns, level):
    sides = set()
    for name in names:
        if name not in columns:
            raise ValueError(f"target {name!r} is not a channel of the frame")
        name_side = side(name)
        if name_side not in ("r", "l"):
            raise ValueError(f"cannot tell the side of target {name!r} (need _r/_l, R/L, ...)")
        if leg_segment(name) not in MISSING[level]:
            raise ValueError(
                f"target {name!r} is on a segment a {level} amputee still has; "
                f"the {level} level removes {MISSING[level]}"
            )
        sides.add(name_side)
    if len(sides) != 1:
        raise ValueError("all targets must be on the same side")
    return sides.pop()


def _need_rate(rate, what):
    if not rate:
        raise ValueError(f"{what} need the sampling rate: pass sampling_rate=")
    return float(rate)


def _stretch(labels, bounds, new_bounds):
    if labels is None:
        return None
    return np.concatenate([
        np.repeat(labels[a:a + 1], b2 - a2) for (a, _), (a2, b2) in zip(bounds, new_bounds)
    ])


def _scenario(level, amputated, names, derivatives, causal, resample_to, device=None):
    lines = [
        f"Residual-limb scenario: {level} amputation on the {'right' if amputated == 'r' else 'left'}"
        f" side; target {', '.join(names)}.",
        "Inputs exclude every channel of the lost segments (and lab-frame translations).",
    ]
    if device is not None and device.scenario == "onboard":
        lines[1] = ("Onboard sensing only: the inputs are the prosthesis' own sensors (socket "
                    "IMU, joint encoder, device IMU), no other channel of the body.")
    if device is not None:
        lines.append(
            "Device-side channels (sagittal forward kinematics; each follows the angle "
            "commanded one sample earlier): " + ", ".join(device.channels) + "."
        )
    if derivatives:
        lines.append(
            "Added Savitzky-Golay velocities (_vel) and accelerations (_acc), per trial, "
            + ("causal (past samples only)." if causal else "centred (uses future samples).")
        )
    if resample_to is not None:
        lines.append(f"Resampled per trial to {resample_to} Hz (scipy.signal.resample_poly).")
    return "\n".join(lines) + "\n\n"
