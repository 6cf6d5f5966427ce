"""
Open loop and closed loop
=========================

On a recording, nothing reacts to a prediction: the next sensor sample is the recorded
one, whatever the model said. On a device, the prosthesis moves to the commanded angle,
so its own sensors (the joint encoder, an IMU on the device's shank) show the model's
prediction at the next step, and an error can feed on itself (Dey et al., TMLR 2025).

:func:`~skprospective.datasets.residual_limb` with ``sensors="onboard"`` gives the
sensors a knee prosthesis carries, computed from the angle commanded one sample
earlier; :class:`~skprospective.simulation.KinematicCoupling` recomputes them from the
model's own commands; :func:`~skprospective.simulation.closed_loop` rolls a fitted
estimator forward through it from many starting points and compares with the
open-loop predictions on the same steps.
"""

import matplotlib.pyplot as plt
import numpy as np

from skprospective import TaskIncrementalRegressor
from skprospective.datasets import load_opencap_activities, residual_limb
from skprospective.simulation import KinematicCoupling, closed_loop

gait = residual_limb(load_opencap_activities(tasks="coarse", target="knee_angle_r"),
                     target="knee_angle_r", level="transfemoral", sensors="onboard",
                     resample_to=50)
X, y = gait.data.to_numpy(), np.asarray(gait.target, dtype=float)
print("onboard channels:", gait.feature_names)

# %%
# Replay learns walking and squats; the coupling follows the device's kinematics.
# A gallery budget: 8 epochs, no minimum of steps (the default trains short tasks longer).
model = TaskIncrementalRegressor(strategy="replay", window=16, max_epochs=8, min_steps=0,
                                 random_state=0)
for task in ["walking", "squat"]:
    rows = gait.task == task
    model.partial_fit(X[rows], y[rows], task=task, sequence=gait.sequence[rows])
coupling = KinematicCoupling(gait)

rows = np.flatnonzero(gait.task == "walking")
result = closed_loop(model, X[rows], y[rows], coupling, task="walking",
                     sequence=gait.sequence[rows], horizon=40, n_segments=30,
                     random_state=0, command_limits=(-5.0, 120.0))
print(f"open loop R² {result.open_loop_r2:.3f}, closed loop R² {result.r2:.3f}")
print("median step of divergence, closed loop:", np.median(result.divergence_steps))

# %%
# Top: three rollouts of 40 steps (0.8 s) from random starts in walking. The recorded
# angle is black; the open-loop prediction (dashed) sees the recorded sensors, the
# closed-loop one (solid) sees sensors that followed its own earlier commands. Look at
# where the solid line leaves the dashed one: from there the model is predicting from
# states its own errors created. Bottom: the RMSE over all 30 rollouts at each step.
step = np.arange(result.targets.shape[1])
seconds = step / gait.sampling_rate
fig, axes = plt.subplots(2, 3, figsize=(12, 6), sharex=True)
for k, ax in enumerate(axes[0]):
    ax.plot(seconds, result.targets[k, :, 0], color="black", lw=2, label="recorded")
    ax.plot(seconds, result.open_loop_predictions[k, :, 0], "--", label="open loop")
    ax.plot(seconds, result.predictions[k, :, 0], label="closed loop")
    ax.set_title(f"rollout {k + 1}")
    ax.set_ylabel("knee flexion (deg)")
axes[0, 0].legend(fontsize=8)
bottom = fig.add_subplot(2, 1, 2)
for ax in axes[1]:
    ax.remove()
bottom.plot(seconds, result.open_loop_error_by_step, "--", label="open loop")
bottom.plot(seconds, result.error_by_step, label="closed loop")
bottom.set_xlabel("time since the start of the rollout (s)")
bottom.set_ylabel("RMSE over rollouts (deg)")
bottom.legend()
fig.tight_layout()
plt.show()
