"""
Continual-learning strategies on three synthetic gait tasks
===========================================================

Learn three locomotion tasks one after another with several continual-learning
strategies of :class:`~skprospective.TaskIncrementalRegressor`, and with a classic
scikit-learn pipeline that is simply refitted on everything seen so far. The protocol
runner :func:`~skprospective.evaluation.task_incremental` evaluates every task after
every stage; the heat maps show the stage x task R² matrix, the curves how the first
task is remembered. The data is synthetic
(:func:`~skprospective.datasets.make_gait_tasks`), so the numbers only illustrate the
API; :doc:`/benchmarks` has the real-data comparison. The estimators train on one
thread by default (``n_threads="auto"``), which is fastest for networks this small.
"""

import matplotlib.pyplot as plt
import numpy as np
from sklearn.linear_model import Ridge
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from skprospective import TaskIncrementalRegressor
from skprospective.datasets import make_gait_tasks
from skprospective.evaluation import plot_stage_curves, plot_task_matrix, task_incremental
from skprospective.preprocessing import CausalWindows
from skprospective.strategies import EWC

# %%
# Three tasks, each split in time: the first 70 % to learn, the rest to test.
bunch = make_gait_tasks(n_tasks=3, n_samples=600, random_state=0)
X, y = bunch.data.to_numpy(), np.asarray(bunch.target, dtype=float).ravel()
task, sequence = np.asarray(bunch.task), np.asarray(bunch.sequence)
tasks = {}
for label in bunch.task_names:
    Xt, yt, st = X[task == label], y[task == label], sequence[task == label]
    n = int(0.7 * len(Xt))
    tasks[label] = (Xt[:n], yt[:n], Xt[n:], yt[n:], st[:n], st[n:])

# %%
# The same network and budget for every strategy; a strategy is an object
# with its own hyper-parameters (``EWC(ewc_lambda=10.0)``), or its short name.
common = dict(window=16, max_epochs=6, min_steps=0, random_state=0)
models = {
    "none": TaskIncrementalRegressor(strategy="none", **common),
    "ewc": TaskIncrementalRegressor(strategy=EWC(ewc_lambda=10.0), **common),
    "gem": TaskIncrementalRegressor(strategy="gem", **common),
    "pnn": TaskIncrementalRegressor(strategy="pnn", **common),
    "replay": TaskIncrementalRegressor(strategy="replay", **common),
    # No continual mode: refitted at every stage on all training data seen so far.
    "ridge (refit)": make_pipeline(CausalWindows(window=16), StandardScaler(), Ridge()),
}
results = {name: task_incremental(model, tasks) for name, model in models.items()}
for name, result in results.items():
    print(f"{name:14s} final mean R² {result.final['r2'].mean():.3f}  "
          f"mean FR {result.forgetting.mean():+.3f}  train {sum(result.fit_seconds):.1f} s")

# %%
# Stage x task R² matrices (:func:`~skprospective.evaluation.plot_task_matrix`): row
# ``i`` is "after learning task ``i``", column ``j`` the task scored; faded cells are
# tasks not learned yet. Forgetting shows as the colour of a column fading downwards
# from its diagonal cell: compare ``none`` (fine-tuning) with ``replay``. PNN's old
# columns are frozen, so its rows never change below the diagonal.
fig, axes = plt.subplots(2, 3, figsize=(14, 7))
for ax, (name, result) in zip(axes.ravel(), results.items()):
    plot_task_matrix(result, ax=ax)
    ax.set_title(name)
fig.tight_layout()

# %%
# Forgetting curves (:func:`~skprospective.evaluation.plot_stage_curves`): each task's
# held-out R² at every stage from the one that learned it. A falling line is a task
# being forgotten; compare the first task's line under fine-tuning and under replay.
fig, axes = plt.subplots(1, 2, figsize=(10, 3.5), sharey=True)
for ax, name in zip(axes, ["none", "replay"]):
    plot_stage_curves(results[name], ax=ax)
    ax.set_title(name)
fig.tight_layout()
plt.show()
