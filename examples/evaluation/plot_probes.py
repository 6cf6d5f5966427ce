"""
Probing the backbone's features for the task
============================================

Does the shared backbone ``f_s`` know which activity it is looking at? A probe is a
simple classifier trained to tell the task from frozen features;
:func:`~skprospective.evaluation.probe` fits one (linear, or a small MLP) with
cross-validation over contiguous time blocks
(:func:`~skprospective.evaluation.contiguous_folds`), because neighbouring windows
overlap and shuffled folds would leak. Here it probes the features of a network that
learned four activities in sequence (``model.transform``), and, as a reference, the
raw sensor sample of the present.
"""

import matplotlib.pyplot as plt
import numpy as np
from sklearn.preprocessing import FunctionTransformer

from skprospective import TaskIncrementalRegressor
from skprospective.datasets import load_opencap_activities, residual_limb
from skprospective.evaluation import probe

gait = residual_limb(load_opencap_activities(tasks="coarse", target="knee_angle_r"),
                     target="knee_angle_r", level="transfemoral", resample_to=50)
X, y = gait.data.to_numpy(), np.asarray(gait.target, dtype=float)

model = TaskIncrementalRegressor(strategy="replay", window=16, max_epochs=5, min_steps=0,
                                 random_state=0)
for task in gait.task_names:
    rows = gait.task == task
    model.partial_fit(X[rows], y[rows], task=task, sequence=gait.sequence[rows])

# %%
# Probe the 32 backbone features and the 81 raw channels of the present sample, linear
# and MLP, three contiguous folds each, on every fourth sample (neighbouring samples
# are nearly the same, and the probes stay fast). The features are computed on the
# full-rate recording, so every window is the one the network sees.
frozen = {"backbone features": model.transform(X, sequence=gait.sequence)[::4],
          "raw sample": X[::4]}
labels = gait.task[::4]
results = {}
for name, features in frozen.items():
    identity = FunctionTransformer().fit(features)  # probe() calls transform on its input
    for kind in ("linear", "mlp"):
        results[name, kind] = probe(identity, features, labels, kind=kind, cv=3,
                                    random_state=0)
        print(f"{name:>17} {kind:>6}: balanced accuracy "
              f"{results[name, kind]['balanced_accuracy']:.3f}")
chance = results["raw sample", "linear"]["chance_balanced_accuracy"]

# %%
# Balanced accuracy of telling the four activities apart (bars: mean over the three
# folds, whiskers: their standard deviation; dashed: chance, 1/4). Both are far above
# chance: the backbone's 32 features encode the activity although the network was
# never told to classify it; compare them with the 81 raw channels of one sample.
names = [f"{name}\n{kind}" for name, kind in results]
means = [r["balanced_accuracy"] for r in results.values()]
stds = [r["balanced_accuracy_std"] for r in results.values()]
fig, ax = plt.subplots(figsize=(7, 3.8))
ax.bar(names, means, yerr=stds, capsize=4,
       color=["tab:blue", "tab:blue", "tab:gray", "tab:gray"])
ax.axhline(chance, color="black", ls="--", label="chance")
ax.set_ylabel("balanced accuracy (fraction)")
ax.set_ylim(0, 1.05)
ax.set_title("Which activity is it? Probes on frozen features")
ax.legend(loc="lower right")
fig.tight_layout()
plt.show()
