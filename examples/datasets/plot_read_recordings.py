"""
Reading your own recordings
===========================

The readers of :mod:`skprospective.datasets` take the files motion-capture pipelines
write: OpenSim storage files (``.mot``/``.sto``, :func:`~skprospective.datasets.read_opensim_storage`),
BVH skeleton animations (:func:`~skprospective.datasets.read_bvh`) and CSV files in the
EPIC Lab treadmill layout (:func:`~skprospective.datasets.read_epic_csv`). Each gives a
DataFrame indexed by time; :func:`~skprospective.datasets.residual_limb` then keeps
only what a prosthesis user's residual body offers as inputs, with velocities from a
causal filter.

This example writes one small file of each kind to a temporary folder (a real walking
trial of the bundled OpenCap set for the ``.mot`` file, made-up signals for the other
two), reads them back and plots what came out.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from skprospective.datasets import (
    load_opencap_activities,
    read_bvh,
    read_epic_csv,
    read_opensim_storage,
    residual_limb,
)

folder = Path(tempfile.mkdtemp(prefix="skprospective-example-"))

# %%
# An OpenSim ``.mot`` file: a header up to ``endheader``, then a tab-separated table
# with a ``time`` column. Here: the first walking trial of the bundled set.
gait = load_opencap_activities(tasks="coarse", target="knee_angle_r")
trial = gait.sequence == gait.sequence[0]
table = gait.data[trial].copy()
table.insert(0, "time", gait.time[trial])
table["knee_angle_r"] = np.asarray(gait.target)[trial]
header = ["walking trial", "version=1", f"nRows={len(table)}",
          f"nColumns={table.shape[1]}", "inDegrees=yes", "endheader"]
mot = folder / "walking.mot"
mot.write_text("\n".join(header) + "\n" + table.to_csv(sep="\t", index=False))
coordinates = read_opensim_storage(mot)
print(f"{mot.name}: {coordinates.shape[0]} rows at {coordinates.attrs['sampling_rate']} Hz")

# %%
# The transfemoral scenario of that recording: the right shank and foot channels are
# gone, angular velocities are added, the right knee angle is the target.
amputee = residual_limb(coordinates, target="knee_angle_r", level="transfemoral")
print(f"{amputee.data.shape[1]} inputs, e.g. {list(amputee.feature_names[:3])}")

# %%
# A BVH file: a skeleton (``HIERARCHY``) and one row of channel values per frame
# (``MOTION``), here a hip and a knee swinging at one stride per second, 60 frames/s.
t = np.arange(120) / 60
hip = 20 * np.sin(2 * np.pi * t)
knee = 30 + 30 * np.sin(2 * np.pi * t - 1.2)
bvh = folder / "swing.bvh"
bvh.write_text("\n".join([
    "HIERARCHY", "ROOT hip", "{", "  OFFSET 0 90 0", "  CHANNELS 1 Xrotation",
    "  JOINT knee", "  {", "    OFFSET 0 -45 0", "    CHANNELS 1 Xrotation",
    "    End Site", "    {", "      OFFSET 0 -45 0", "    }", "  }", "}",
    "MOTION", f"Frames: {len(t)}", f"Frame Time: {1 / 60:.6f}",
    *[f"{a:.3f} {b:.3f}" for a, b in zip(hip, knee)],
]) + "\n")
skeleton = read_bvh(bvh)
print(f"{bvh.name}: columns {list(skeleton.columns)}, parents {skeleton.attrs['parents']}")

# %%
# A CSV file in the EPIC layout: the hip angle, 12 thigh/trunk IMU channels, the gait
# percentage and the belt speed, with no time column (100 Hz assumed).
columns = ["Hip Angle"] + [f"{s} {k} {a}" for s in ("Thigh", "Trunk")
                           for k in ("Acc", "Gyro") for a in "XYZ"] + ["Gait Percent", "Speed"]
n = 300
phase = (np.arange(n) / 110) % 1.0
rows = np.column_stack([25 * np.sin(2 * np.pi * phase)]
                       + [np.cos(2 * np.pi * phase + k) for k in range(12)]
                       + [100 * phase, np.full(n, 1.0)])
csv = folder / "AB01_10.csv"
csv.write_text(",".join(columns) + "\n"
               + "\n".join(",".join(f"{v:.4f}" for v in row) for row in rows) + "\n")
treadmill = read_epic_csv(csv)
print(f"{csv.name}: {treadmill.shape}, rate assumed: {treadmill.attrs['sampling_rate_assumed']}")

# %%
# What the readers returned. Top: the recorded right knee angle of the ``.mot`` file
# (the target) and the residual-limb input channels derived from the left knee, its
# velocity scaled down to share the axis; look at the velocity crossing zero at each
# peak of the angle, as a derivative must. Bottom left: the two BVH joint angles.
# Bottom right: the EPIC CSV's hip angle, on a time axis the reader made from the
# assumed rate.
fig = plt.figure(figsize=(11, 6))
top = fig.add_subplot(2, 1, 1)
top.plot(amputee.time, amputee.target, label="knee_angle_r (target)")
top.plot(amputee.time, amputee.data["knee_angle_l"], label="knee_angle_l (input)")
top.plot(amputee.time, amputee.data["knee_angle_l_vel"] / 10,
         label="knee_angle_l_vel / 10 (input, deg/s ÷ 10)")
top.set_xlabel("time (s)")
top.set_ylabel("angle (deg)")
top.set_title(f"{mot.name} through residual_limb(level='transfemoral')")
top.legend(fontsize=8, loc="upper right")
left = fig.add_subplot(2, 2, 3)
left.plot(skeleton.index, skeleton["hip_Xrotation"], label="hip_Xrotation")
left.plot(skeleton.index, skeleton["knee_Xrotation"], label="knee_Xrotation")
left.set_xlabel("time (s)")
left.set_ylabel("joint rotation (deg)")
left.set_title(bvh.name, fontsize=10)
left.legend(fontsize=8)
right = fig.add_subplot(2, 2, 4)
right.plot(treadmill.index, treadmill["Hip Angle"])
right.set_xlabel("time (s, from the assumed 100 Hz)")
right.set_ylabel("hip angle (deg)")
right.set_title(csv.name, fontsize=10)
fig.tight_layout()
plt.show()
