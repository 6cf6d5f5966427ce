"""Gait datasets: file readers, loaders, a residual-limb scenario builder and synthetic tasks.

:func:`residual_limb` can add the device-side sensors of a prosthesis (sagittal forward
kinematics, :class:`DeviceSensors`) for closed-loop simulation.

Every loader returns a :class:`~sklearn.utils.Bunch` with ``data``, ``target``,
``task``, ``sequence``, ``subject``, ``time``, ``feature_names``,
``target_names``, ``task_names``, ``sampling_rate`` and ``DESCR``; ``task`` and
``sequence`` go straight to the estimators' ``task=`` / ``sequence=``.
"""

from ._bvh import read_bvh
from ._cmu import load_cmu_locomotion
from ._epic import load_epic_treadmill, read_epic_csv
from ._hamner import load_hamner_running
from ._kinematics import DeviceSensors
from ._opencap import load_opencap_activities
from ._opensim import read_opensim_storage
from ._residual import residual_limb
from ._synthetic import make_gait_tasks

__all__ = [
    "DeviceSensors",
    "load_cmu_locomotion",
    "load_epic_treadmill",
    "load_hamner_running",
    "load_opencap_activities",
    "make_gait_tasks",
    "read_bvh",
    "read_epic_csv",
    "read_opensim_storage",
    "residual_limb",
]
