"""
Learning locomotion tasks one after another
===========================================

A knee prosthesis must produce the knee angle from what its sensors see on the rest of
the body. Here a :class:`~skprospective.ProspectiveRehearsalRegressor` learns the right
knee angle of a (simulated) transfemoral prosthesis user from the residual body in the
bundled real OpenCap recordings, one activity after another, and still predicts the
first activity at the end.
"""

import matplotlib.pyplot as plt
import numpy as np

from skprospective import ProspectiveRehearsalRegressor
from skprospective.datasets import load_opencap_activities, residual_limb

# %%
# The residual body of a right transfemoral amputee: every channel of the right shank
# and foot is removed, velocities are added, and the target is the right knee angle.
# Resampling to 50 Hz keeps the example fast.
gait = residual_limb(load_opencap_activities(tasks="coarse", target="knee_angle_r"),
                     target="knee_angle_r", level="transfemoral", resample_to=50)
X, y = gait.data.to_numpy(), np.asarray(gait.target, dtype=float)
print(f"{X.shape[1]} input channels, tasks {list(gait.task_names)}")

# %%
# Learn three activities in sequence with
# :meth:`~skprospective.ProspectiveRehearsalRegressor.partial_fit`, holding out the last
# 30 % of each. Each call adds a head for the new task and rehearses the earlier ones
# with samples imagined by their dynamics models.
# A gallery budget: 8 epochs per task, no minimum of steps (the default, min_steps="auto",
# gives a short task at least 2000 optimiser steps at 30 epochs: better, and slower).
model = ProspectiveRehearsalRegressor(window=16, max_epochs=8, min_steps=0, dynamics_epochs=8,
                                      random_state=0)
held_out = {}
for task in ["walking", "sit_to_stand", "squat"]:
    rows = np.flatnonzero(gait.task == task)
    cut = int(0.7 * len(rows))
    model.partial_fit(X[rows[:cut]], y[rows[:cut]], task=task,
                      sequence=gait.sequence[rows[:cut]])
    held_out[task] = rows[cut:]

print("tasks learned:", model.tasks_)
for task, rows in held_out.items():
    r2 = model.score(X[rows], y[rows], task=task, sequence=gait.sequence[rows])
    print(f"{task:>13}: held-out R² = {r2:.3f}")

# %%
# Predicted against recorded knee angle on the held-out walking samples, after all
# three tasks were learned: walking was learned first, so this is what the model
# remembers of it. Look at whether the predicted curve (orange) keeps the timing and
# height of the swing-phase flexion peaks of the recording (blue).
rows = held_out["walking"]
time = np.arange(len(rows)) / gait.sampling_rate
predicted = model.predict(X[rows], task="walking", sequence=gait.sequence[rows])
fig, ax = plt.subplots(figsize=(7, 3))
ax.plot(time, y[rows], label="recorded knee angle")
ax.plot(time, predicted, label="predicted after learning 3 tasks")
ax.set_xlabel("time in the held-out walking samples (s)")
ax.set_ylabel("knee flexion (deg)")
ax.set_title("Walking, remembered after sit-to-stand and squat")
ax.legend(loc="upper right")
fig.tight_layout()
plt.show()
