"""
Stability of predicted gait: Lyapunov exponents
===============================================

A gait trajectory that a prosthesis follows should be as regular as the person's own.
The largest Lyapunov exponent of a trajectory measures how fast nearby states drift
apart (larger: less stable); :func:`~skprospective.evaluation.lyapunov_exponents`
estimates the spectrum with Eckmann et al.'s method (through ``nolds``) and
:func:`~skprospective.evaluation.stability_table` compares several trajectories of the
same recording with the same settings, which is the only meaningful use: the absolute
values depend on the settings.

Here: the recorded knee angle of held-out walking, a model's prediction of it, and the
prediction when the inputs carry Gaussian noise
(:class:`~skprospective.preprocessing.GaussianNoise`).
"""

import matplotlib.pyplot as plt
import numpy as np

from skprospective import TaskIncrementalRegressor
from skprospective.datasets import load_opencap_activities, residual_limb
from skprospective.evaluation import split_task, stability_table
from skprospective.preprocessing import GaussianNoise

gait = residual_limb(load_opencap_activities(tasks="coarse", target="knee_angle_r"),
                     target="knee_angle_r", level="transfemoral")
rows = gait.task == "walking"
X_train, y_train, X_test, y_test, s_train, s_test = split_task(
    gait.data.to_numpy()[rows], np.asarray(gait.target, dtype=float)[rows],
    sequence=gait.sequence[rows], test_size=0.35)
model = TaskIncrementalRegressor(window=32, max_epochs=10, min_steps=0, random_state=0)
model.fit(X_train, y_train, sequence=s_train)

noisy = GaussianNoise(level=0.3, random_state=0).fit(X_test).transform(X_test)
trajectories = {
    "recorded": y_test,
    "predicted": model.predict(X_test, sequence=s_test),
    "predicted, noisy inputs": model.predict(noisy, sequence=s_test),
}

# %%
# The first two exponents of each trajectory, per second (100 Hz, so ``tau=0.01``).
table = stability_table(trajectories, n_exponents=2, emb_dim=10, matrix_dim=4, tau=0.01)
print(table.round(2))

# %%
# Left: each trajectory in the phase plane (knee angle against its rate of change);
# a stable gait retraces one loop per stride, an irregular one smears it. Right: the
# largest exponent λ₁ of each. Compare each prediction's loops and λ₁ with the
# recording's (black): the closer they are, the more the prediction keeps the
# person's own regularity; noise on the inputs shows up as ragged loops.
fig, (phase, bars) = plt.subplots(1, 2, figsize=(11, 4), width_ratios=[1.4, 1])
for name, trajectory in trajectories.items():
    angle = np.asarray(trajectory).ravel()
    phase.plot(angle, np.gradient(angle) * 100, lw=0.8, label=name)
phase.set_xlabel("knee flexion (deg)")
phase.set_ylabel("knee flexion rate (deg/s)")
phase.legend(fontsize=8)
bars.barh(table.index, table["lambda_1"], color=["black", "tab:blue", "tab:orange"])
bars.set_xlabel("largest Lyapunov exponent λ₁ (1/s)")
bars.invert_yaxis()
fig.suptitle("Held-out walking: recorded and predicted knee trajectories")
fig.tight_layout()
plt.show()
