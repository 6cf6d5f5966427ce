"""Loader for the Hamner & Delp (2013) treadmill running speeds (OpenSim IK, 7 subjects)."""

import re
from fractions import Fraction
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.signal import resample_poly

from ._base import load_descr, resolve_tasks, trials_to_bunch
from ._opensim import read_opensim_storage

_FILE = re.compile(r"^(?P<subject>subject\d+)_Run_(?P<speed>\d)\.mot$")

#: The 37 joint coordinates every file holds (markers follow, and differ between files).
COORDINATES = (
    "pelvis_tilt", "pelvis_list", "pelvis_rotation", "pelvis_tx", "pelvis_ty", "pelvis_tz",
    "hip_flexion_r", "hip_adduction_r", "hip_rotation_r", "knee_angle_r", "ankle_angle_r",
    "hip_flexion_l", "hip_adduction_l", "hip_rotation_l", "knee_angle_l", "ankle_angle_l",
    "lumbar_extension", "lumbar_bending", "lumbar_rotation",
    "arm_flex_r", "arm_add_r", "arm_rot_r", "elbow_flex_r", "pro_sup_r",
    "arm_flex_l", "arm_add_l", "arm_rot_l", "elbow_flex_l", "pro_sup_l",
    "subtalar_angle_r", "mtp_angle_r", "subtalar_angle_l", "mtp_angle_l",
    "wrist_flex_r", "wrist_dev_r", "wrist_flex_l", "wrist_dev_l",
)
#: Locked (constant) in every file of the set: no information, never loaded.
LOCKED = ("subtalar_angle_r", "mtp_angle_r", "subtalar_angle_l", "mtp_angle_l",
          "wrist_flex_r", "wrist_dev_r", "wrist_flex_l", "wrist_dev_l")


def _resampled(frame, rate, resample_to):
    """``frame`` at ``resample_to`` Hz (polyphase, per column); its time starts where it did."""
    if resample_to is None or np.isclose(rate, resample_to):
        return frame
    ratio = Fraction(float(resample_to) / float(rate)).limit_denominator(1000)
    values = resample_poly(frame.to_numpy(), ratio.numerator, ratio.denominator, axis=0)
    time = frame.index[0] + np.arange(len(values)) / float(resample_to)
    out = pd.DataFrame(values, columns=frame.columns, index=pd.Index(time, name="time"))
    out.attrs = {**frame.attrs, "sampling_rate": float(resample_to),
                 "resampled_from": float(rate)}
    return out


def load_hamner_running(path, *, target="knee_angle_r", subjects=None, tasks=None,
                        resample_to=100.0, knee_flexion_positive=True):
    """Load treadmill running at 2, 3, 4 and 5 m/s of up to 7 subjects from a folder.

    Real recordings of Hamner & Delp (2013): full-body OpenSim inverse-kinematics joint
    angles of each subject running one trial per belt speed. Each speed is a task
    (``run_2.0`` ... ``run_5.0``), each file a trial; ``subject`` tells the subjects
    apart, so models can be fitted per subject and compared over subjects (the only
    multi-subject set of the project). **Its redistribution terms are not verified, so
    it is never shipped with the package**: pass the folder that holds the files (for
    example ``../shared/datasets/hamner2013-running-speeds``).

    Parameters
    ----------
    path : str or path-like
        Folder with files named ``subject<SS>_Run_<N>.mot`` (``N`` the speed in m/s).
    target : str or list of str, default="knee_angle_r"
        Coordinate(s) to predict.
    subjects : list of str, default=None
        Subjects to load (e.g. ``["subject01", "subject03"]``); None loads all.
    tasks : dict, default=None
        ``{label: new label}`` over ``run_2.0`` ... ``run_5.0`` to merge or select
        speeds; None keeps one task per speed.
    resample_to : float or None, default=100.0
        Common rate in Hz: subject02 was recorded at 120 Hz, the others at 100 Hz, and a
        bunch holds one rate. None keeps the recorded rates, which then must agree (load
        subject02 on its own).
    knee_flexion_positive : bool, default=True
        The running model counts knee flexion as negative; True flips ``knee_angle_r``
        and ``knee_angle_l`` so that flexion is positive, as in the OpenCap set and the
        forward kinematics of :func:`residual_limb`.

    Returns
    -------
    bunch : :class:`~sklearn.utils.Bunch`
        ``data`` (29 joint coordinates: the 37 of the files without the 8 locked ones,
        minus the target; marker columns are never loaded), ``target`` (degrees),
        ``task``, ``sequence`` (file stem), ``subject``, ``time``, ``feature_names``,
        ``target_names``, ``task_names`` (slow to fast), ``sampling_rate`` and
        ``DESCR``, as for :func:`load_opencap_activities`.

    Raises
    ------
    ValueError
        If the folder holds no such file, a file lacks a coordinate, or (with
        ``resample_to=None``) the loaded files' rates differ.

    Examples
    --------
    The data is not redistributable, so the example needs a local copy:

    >>> run = load_hamner_running("path/to/hamner2013-running-speeds")  # doctest: +SKIP
    >>> run.task_names, sorted(set(run.subject))[:2]  # doctest: +SKIP
    (['run_2.0', 'run_3.0', 'run_4.0', 'run_5.0'], ['subject01', 'subject02'])
    """
    folder = Path(path)
    files = sorted(
        (p for p in folder.glob("*.mot") if _FILE.match(p.name)),
        key=lambda p: (int(_FILE.match(p.name)["speed"]), p.name),
    )
    if subjects is not None:
        wanted = set(subjects)
        files = [p for p in files if _FILE.match(p.name)["subject"] in wanted]
    if not files:
        raise ValueError(f"no Hamner running file (subject<SS>_Run_<N>.mot) in {folder}")
    keep = [c for c in COORDINATES if c not in LOCKED]
    trials = []
    for file in files:
        match = _FILE.match(file.name)
        frame = read_opensim_storage(file)
        missing = [c for c in keep if c not in frame.columns]
        if missing:
            raise ValueError(f"{file.name}: lacks the coordinate(s) {missing}")
        rate = float(np.round(frame.attrs["sampling_rate"]))  # 1/120 s is stored rounded
        attrs = {**frame.attrs, "sampling_rate": rate}
        frame = frame[keep].copy()
        frame.attrs = attrs
        if knee_flexion_positive:
            frame[["knee_angle_r", "knee_angle_l"]] *= -1.0
        trials.append({
            "frame": _resampled(frame, rate, resample_to),
            "task": f"run_{int(match['speed']):.1f}",
            "sequence": file.stem, "subject": match["subject"],
        })
    if tasks is not None:
        fine = list(dict.fromkeys(t["task"] for t in trials))
        mapping = resolve_tasks(tasks, {}, fine)
        trials = [dict(t, task=mapping[t["task"]]) for t in trials if mapping[t["task"]]]
    return trials_to_bunch(trials, target=target, descr=load_descr("hamner_running"))
