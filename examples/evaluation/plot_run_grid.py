"""
Experiment grids on processes and on a Dask cluster
===================================================

Comparing strategies means many independent trainings: strategies x seeds x task
streams. :func:`~skprospective.evaluation.run_grid` runs every cell through
:func:`~skprospective.evaluation.task_incremental` and returns one tidy DataFrame. The
same call runs serially, on local processes (``n_jobs``), or on a Dask cluster (inside
``joblib.parallel_backend("dask")`` with a ``distributed.Client``), and gives the same
numbers for the same seeds. Each estimator trains on one torch thread by default
(``n_threads="auto"``), so parallel cells do not fight over cores.
"""

import joblib
import matplotlib.pyplot as plt
import numpy as np
from distributed import Client, LocalCluster

from skprospective import TaskIncrementalRegressor
from skprospective.datasets import make_gait_tasks
from skprospective.evaluation import run_grid

# %%
# Three synthetic gait tasks, learned in order; two strategies x two seeds.
gait = make_gait_tasks(n_tasks=3, n_samples=300, random_state=0)
X, y = gait.data.to_numpy(), np.asarray(gait.target, dtype=float).ravel()
task = np.asarray(gait.task)
stream = {label: (X[task == label], y[task == label]) for label in dict.fromkeys(task)}
estimators = {name: TaskIncrementalRegressor(strategy=name, window=8, max_epochs=3, min_steps=0)
              for name in ("none", "replay")}
seeds = [0, 1]

# %%
# Serially, then on a two-worker Dask cluster started here (one thread per worker).
serial = run_grid(estimators, {"gait": stream}, seeds=seeds, progress=False)
with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                  dashboard_address=None) as cluster, Client(cluster):
    with joblib.parallel_backend("dask"):
        on_dask = run_grid(estimators, {"gait": stream}, seeds=seeds, progress=False)
same = np.allclose(serial["value"], on_dask["value"], equal_nan=True)
print(f"{len(serial)} rows; Dask results identical to the serial run: {same}")

# %%
# R² of every task after the last one, per strategy and seed.
r2 = serial[(serial["metric"] == "r2") & (serial["stage"] == serial["stage"].max())]
fig, ax = plt.subplots(figsize=(6, 3.5), constrained_layout=True)
for offset, (name, part) in zip((-0.15, 0.15), r2.groupby("estimator")):
    labels = list(stream)
    for seed, rows in part.groupby("seed"):
        values = rows.set_index("task").loc[labels, "value"]
        ax.plot(np.arange(len(labels)) + offset, values, "o", label=f"{name}, seed {seed}")
ax.set_xticks(range(len(stream)), list(stream))
ax.set_xlabel("task (learned in this order)")
ax.set_ylabel("held-out R² after the last task")
ax.set_title("run_grid: 2 strategies x 2 seeds (replay keeps the early tasks)")
ax.legend(fontsize=8)
plt.show()
