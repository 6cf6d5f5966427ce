"""
What prospective rehearsal rehearses
====================================

Prospective rehearsal (Dey et al., TMLR 2025) keeps, for every earlier task, a sample of
time steps, and rehearses each twice: the recorded window, and a window whose newest
sample is *imagined* by the task's dynamics model ``g_t`` from the previous sample and
the network's own prediction, ``x̂_k = g_t(x_{k-1}, f(window ending at k-1))``. Where
the network's prediction was off, the imagined sample moves away from the recorded
one: the network rehearses the states its own errors would lead to.

This example fits :class:`~skprospective.ProspectiveRehearsalRegressor` on two real
activities with the sensors a knee prosthesis carries (``sensors="onboard"``: a socket
IMU, the knee encoder and the device's shank IMU), and looks inside: the kept steps
(:class:`~skprospective.rehearsal.TaskBalancedReservoir`), the imagined windows
(:meth:`Prospective.imagine <skprospective.strategies.Prospective.imagine>`) and how
strongly each ``g_t`` responds to the angle
(:class:`~skprospective.simulation.DynamicsSensitivity`).
"""

import matplotlib.pyplot as plt
import numpy as np

from skprospective import ProspectiveRehearsalRegressor
from skprospective.datasets import load_opencap_activities, residual_limb

gait = residual_limb(load_opencap_activities(tasks="coarse", target="knee_angle_r"),
                     target="knee_angle_r", level="transfemoral", sensors="onboard",
                     resample_to=50)
X, y = gait.data.to_numpy(), np.asarray(gait.target, dtype=float)
print("channels:", gait.feature_names)

est = ProspectiveRehearsalRegressor(window=16, max_epochs=5, min_steps=0, dynamics_epochs=10,
                                    random_state=0)
for task in ["walking", "squat"]:
    rows = gait.task == task
    est.partial_fit(X[rows], y[rows], task=task, sequence=gait.sequence[rows])

# %%
# The reservoir's kept steps of the first task, and what the strategy builds from them.
items = est.buffer_.items["walking"]
imagined, targets, originals, steps = est.strategy_.imagine(est.module_, 0, items)
print(f"{len(items)} kept steps of 'walking'; rehearsal samples per task:",
      {task: len(samples[0]) for task, samples in est.rehearsal_samples_.items()})
for task, sensitivity in est.strategy_.dynamics_sensitivity_.items():
    print(f"g for {task!r}: most responsive channel "
          f"{gait.feature_names[sensitivity.most_responsive]!r}, "
          f"share of its error the angle explains {sensitivity.max_share:.2f}")

# %%
# Newest sample of each rehearsed window, recorded (x axis) against imagined (y axis),
# per channel, in raw units. Points on the diagonal are steps where the imagination
# agrees with the recording; the knee encoder (it reads the last command, i.e. the
# network's own prediction) and the device's shank IMU move off it by the network's
# error, while the socket IMU on the residual thigh barely changes.
scale, mean = est.x_scale_, est.x_mean_
newest_original = originals[:, -1].numpy() * scale + mean
newest_imagined = imagined[:, -1].numpy() * scale + mean
units = ["deg", "deg/s", "deg", "deg", "deg/s"]
fig, axes = plt.subplots(1, X.shape[1], figsize=(14, 3.2))
for j, ax in enumerate(axes):
    ax.plot(newest_original[:, j], newest_imagined[:, j], ".", ms=3, alpha=0.6)
    lo, hi = np.percentile(np.r_[newest_original[:, j], newest_imagined[:, j]], [1, 99])
    ax.plot([lo, hi], [lo, hi], color="black", lw=0.8)
    ax.set_title(gait.feature_names[j], fontsize=9)
    ax.set_xlabel(f"recorded ({units[j]})")
axes[0].set_ylabel("imagined by g (same unit)")
fig.suptitle("Walking rehearsal: recorded vs imagined newest sample of each window")
fig.tight_layout()
plt.show()
