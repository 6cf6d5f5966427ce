"""
Backbones at an equal parameter budget
======================================

The shared backbone ``f_s`` can be a temporal convolutional network (the paper's
choice), an LSTM, a transformer, an MLP or a linear map of the window. Comparing them
fairly means giving them the same number of parameters:
:func:`~skprospective.nn.size_backbone` finds the width of each backbone whose
parameter count is closest to a budget, and
:func:`~skprospective.nn.backbone_parameter_table` does it for all of them.
"""

import time

import matplotlib.pyplot as plt
import numpy as np

from skprospective import TaskIncrementalRegressor
from skprospective.datasets import make_gait_tasks
from skprospective.evaluation import task_incremental
from skprospective.nn import (
    backbone_parameter_table,
    count_parameters,
    make_backbone,
    size_backbone,
)

gait = make_gait_tasks(n_tasks=3, n_samples=500, random_state=0)
X, y = gait.data.to_numpy(), np.asarray(gait.target, dtype=float)
n_features, window = X.shape[1], 16

# %%
# The budget is that of a small TCN (16 channels): ``size_backbone`` sizes one backbone
# to a reference, ``backbone_parameter_table`` sizes all of them.
budget = count_parameters(make_backbone("tcn", n_features, window, channels=16))
print("budget:", budget, "parameters")
print("LSTM of that size:", size_backbone("lstm", n_features, window, reference="tcn",
                                          channels=16)["kwargs"])
table = backbone_parameter_table(n_features, window, target_parameters=budget)
print(table[["backbone", "kwargs", "n_parameters", "ratio"]].to_string(index=False))

# %%
# Learn the three tasks in sequence with replay, once per backbone, and score every
# task after the last one (:func:`~skprospective.evaluation.task_incremental`).
tasks = {label: (X[gait.task == label], y[gait.task == label]) for label in gait.task_names}
scores, seconds, counted = {}, {}, {}
for row in table.itertuples():
    est = TaskIncrementalRegressor(backbone=row.backbone, backbone_params=row.kwargs,
                                   strategy="replay", window=window, max_epochs=12,
                                   min_steps=0, lr=3e-3, random_state=0)
    start = time.perf_counter()
    result = task_incremental(est, tasks, test_size=0.25)
    seconds[row.backbone] = time.perf_counter() - start
    scores[row.backbone] = result.final["r2"].to_numpy()
    counted[row.backbone] = count_parameters(result.estimator.module_.backbone)
    print(f"{row.backbone:>12}: mean R² {scores[row.backbone].mean():.3f}, "
          f"{seconds[row.backbone]:.1f} s")

# %%
# Left: each backbone's parameter count against the budget (dashed line); they agree
# within a few per cent, so the comparison on the right is at equal capacity. Right:
# held-out R² of every task after the last one (dots: tasks, bar: mean), with the
# training time of the whole sequence in the label.
names = list(scores)
fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
left.barh(names, [counted[n] for n in names], color="tab:purple", alpha=0.7)
left.axvline(budget, color="black", ls="--", label="budget")
left.set_xlabel("backbone parameters (count)")
left.legend(loc="lower right")
left.invert_yaxis()
right.barh(names, [scores[n].mean() for n in names], color="tab:blue", alpha=0.7)
for i, n in enumerate(names):
    right.plot(scores[n], [i] * len(scores[n]), "k.")
    right.annotate(f"{seconds[n]:.0f} s", (0.02, i), va="center", color="white")
right.set_xlabel("held-out R² after the last task")
right.set_xlim(0, 1)
fig.tight_layout()
plt.show()
