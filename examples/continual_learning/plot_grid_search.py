"""
Tuning a strategy with GridSearchCV
===================================

A strategy is an estimator-like object, so scikit-learn's searches reach its
hyper-parameters as ``strategy__<name>`` and can swap the strategy itself. Two things
make a search tune *continual* learning:

* ``fit_mode="sequential"``: ``fit`` learns the tasks one after another (as
  ``partial_fit`` task by task), so there is an earlier task to protect;
* ``cv=task_holdout_split(task)``: the held-out part is the end of *every* task, and
  :data:`~skprospective.metrics.r2_scorer` scores it after the last task.

``task`` reaches ``fit`` and the scorer through scikit-learn's metadata routing.
"""

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import sklearn
from sklearn.model_selection import GridSearchCV

from skprospective import TaskIncrementalRegressor
from skprospective.datasets import make_gait_tasks
from skprospective.evaluation import task_holdout_split
from skprospective.metrics import r2_scorer
from skprospective.strategies import EWC, SI, Prospective, Replay

sklearn.set_config(enable_metadata_routing=True)

# %%
# Three synthetic gait tasks (:func:`~skprospective.datasets.make_gait_tasks`).
gait = make_gait_tasks(n_tasks=3, n_samples=500, random_state=0)
X, y, task = gait.data.to_numpy(), np.asarray(gait.target, dtype=float), gait.task

est = TaskIncrementalRegressor(strategy=EWC(), fit_mode="sequential", head="shared",
                               window=8, max_epochs=5, min_steps=0, random_state=0)
est.set_fit_request(task=True)
cv = task_holdout_split(task, test_size=0.25)

# %%
# First a search over EWC's penalty weight λ.
search = GridSearchCV(est, {"strategy__ewc_lambda": [0.0, 10.0, 1000.0, 1e5]}, cv=cv,
                      scoring=r2_scorer, refit=False).fit(X, y, task=task)
lambdas = pd.DataFrame(search.cv_results_)[["param_strategy__ewc_lambda", "mean_test_score"]]
print(lambdas.to_string(index=False))

# %%
# Then a search over whole strategy objects, each with its own parameters.
strategies = [Replay(), Prospective(dynamics_epochs=5), EWC(ewc_lambda=1000.0),
              SI(si_lambda=100.0)]
compare = GridSearchCV(est, {"strategy": strategies}, cv=cv,
                       scoring=r2_scorer, refit=False).fit(X, y, task=task)
print("best:", compare.best_params_["strategy"])

# %%
# Left: held-out R² over all three tasks after the last one, against EWC's λ (log
# scale; λ = 0 is plain fine-tuning, drawn at the left edge). Right: the same score
# for each strategy object. Look at the trade-off on the left: a weak penalty leaves
# the score at fine-tuning's, a very strong one stops the network from learning the
# later tasks; on the right, the rehearsal strategies against the two penalties.
fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.6), width_ratios=[1, 1.3])
lam = lambdas["param_strategy__ewc_lambda"].astype(float).to_numpy()
left.semilogx(np.where(lam > 0, lam, 1.0), lambdas["mean_test_score"], "o-")
left.set_xlabel("EWC penalty weight λ (λ = 0 drawn at 1)")
left.set_ylabel("held-out R² after the last task")
left.set_title("strategy__ewc_lambda")
names = [type(s).__name__ for s in compare.cv_results_["param_strategy"]]
right.barh(names, compare.cv_results_["mean_test_score"], color="tab:green")
right.set_xlabel("held-out R² after the last task")
right.set_title("strategy")
right.invert_yaxis()
fig.tight_layout()
plt.show()

sklearn.set_config(enable_metadata_routing=False)
