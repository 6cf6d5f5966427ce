"""
Comparing every strategy with cross_validate
============================================

:func:`sklearn.model_selection.cross_validate` with a task-aware scorer scores each
continual-learning strategy of :data:`~skprospective.strategies.STRATEGIES` on held-out
data of every task after the last task. The splits come from
:func:`~skprospective.evaluation.task_holdout_split`: each holds out the end of every
task (here the last 25 %; add more splits to the list for more folds), and
:data:`~skprospective.metrics.r2_scorer` passes ``task`` on to ``predict``.
"""

import matplotlib.pyplot as plt
import numpy as np
import sklearn
from sklearn.model_selection import cross_validate

from skprospective import TaskIncrementalRegressor
from skprospective.datasets import make_gait_tasks
from skprospective.evaluation import task_holdout_split
from skprospective.metrics import neg_rmse_scorer, r2_scorer
from skprospective.strategies import STRATEGIES

sklearn.set_config(enable_metadata_routing=True)

gait = make_gait_tasks(n_tasks=3, n_samples=400, random_state=0)
X, y, task = gait.data.to_numpy(), np.asarray(gait.target, dtype=float), gait.task
cv = task_holdout_split(task, test_size=0.25)

# %%
# One estimator per strategy name, the same small network and budget for all (the
# dynamics models of prospective rehearsal and its matched-noise control get a short
# budget too).
results = {}
for name, strategy in STRATEGIES.items():
    params = {"dynamics_epochs": 5} if name in ("prospective", "matched_noise") else {}
    est = TaskIncrementalRegressor(strategy=strategy(**params), fit_mode="sequential",
                                   window=8, max_epochs=6, min_steps=0, batch_size=50,
                                   random_state=0)
    est.set_fit_request(task=True)
    results[name] = cross_validate(est, X, y, cv=cv, params={"task": task},
                                   scoring={"r2": r2_scorer, "rmse": neg_rmse_scorer})
    print(f"{name:>14}: R² {results[name]['test_r2'].mean():.3f}  "
          f"fit {results[name]['fit_time'].mean():.1f} s")

# %%
# Left: held-out R² over all three tasks, after they were learned in order (one dot
# per split); a low bar is a strategy that forgot the first tasks. Right: the wall time of one sequential fit of the three tasks, to set
# against the score.
names = list(results)
r2 = np.array([results[n]["test_r2"] for n in names])
fit = np.array([results[n]["fit_time"].mean() for n in names])
fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
left.barh(names, r2.mean(axis=1), color="tab:blue", alpha=0.7)
for i, row in enumerate(r2):
    left.plot(row, [i] * len(row), "k.", ms=5)
left.set_xlabel("held-out R² after the last task")
left.invert_yaxis()
right.barh(names, fit, color="tab:gray")
right.set_xlabel("fit time of 3 tasks (s)")
fig.suptitle("cross_validate over every strategy (synthetic gait, 3 tasks)")
fig.tight_layout()
plt.show()

sklearn.set_config(enable_metadata_routing=False)
