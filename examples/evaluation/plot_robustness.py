"""
Robustness to sensor noise and FGSM attacks
===========================================

How much does a model's accuracy drop when its inputs are perturbed? Dey et al.
(TMLR 2025) test two perturbations: white Gaussian noise, and the Fast Gradient Sign
Method (FGSM), which pushes every input sample in the direction that increases the
error most. :func:`~skprospective.evaluation.noise_sweep` and
:func:`~skprospective.evaluation.fgsm_sweep` score several fitted estimators on the
same perturbed inputs; :func:`~skprospective.evaluation.plot_robustness` draws the
curves. The FGSM sweep also scores random-sign perturbations of the same size, which a
real attack must beat.
"""

import matplotlib.pyplot as plt
import numpy as np

from skprospective import TaskIncrementalRegressor
from skprospective.datasets import load_opencap_activities, residual_limb
from skprospective.evaluation import fgsm_sweep, noise_sweep, plot_robustness, split_task

gait = residual_limb(load_opencap_activities(tasks="coarse", target="knee_angle_r"),
                     target="knee_angle_r", level="transfemoral", resample_to=50)
X, y = gait.data.to_numpy(), np.asarray(gait.target, dtype=float)

# %%
# Replay and prospective rehearsal learn walking, then squats; both are tested on the
# held-out end of walking.
models = {name: TaskIncrementalRegressor(strategy=name, window=16, max_epochs=6, min_steps=0,
                                         random_state=0)
          for name in ("replay", "prospective")}
test = {}
for task in ["walking", "squat"]:
    rows = gait.task == task
    X_train, y_train, X_test, y_test, s_train, s_test = split_task(
        X[rows], y[rows], sequence=gait.sequence[rows], test_size=0.3)
    for model in models.values():
        model.partial_fit(X_train, y_train, task=task, sequence=s_train)
    test[task] = X_test, y_test, s_test
X_test, y_test, s_test = test["walking"]

# %%
# Noise of 0 to 1 times each channel's standard deviation, three draws per level; FGSM
# of the same sizes (``tau`` in units of each channel's standard deviation).
noise = noise_sweep(models, X_test, y_test, levels=(0.0, 0.1, 0.25, 0.5, 1.0),
                    task="walking", sequence=s_test, n_repeats=3, random_state=0)
attack = fgsm_sweep(models, X_test, y_test, taus=(0.0, 0.05, 0.1, 0.25, 0.5),
                    task="walking", sequence=s_test, n_repeats=3, random_state=0)
print(attack.pivot_table(index="tau", columns=["estimator", "attack"], values="r2").round(3))

# %%
# Held-out R² on walking against the perturbation size: left Gaussian noise (band: ±
# one standard deviation over the draws), right FGSM (solid) and its random-sign
# control (dashed). Look at how much steeper the FGSM curves fall than their
# controls: the attack finds the directions the models are sensitive to.
fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
plot_robustness(noise, ax=left)
left.set_xlabel("noise std (× each channel's std)")
left.set_ylabel("held-out R² (walking)")
left.set_title("Gaussian noise")
plot_robustness(attack, attack=None, ax=right)
right.set_xlabel("FGSM step τ (× each channel's std)")
right.set_title("FGSM (solid) and random signs (dashed)")
fig.tight_layout()
plt.show()
