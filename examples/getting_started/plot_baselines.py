"""
Classic baselines on causal windows
===================================

Any scikit-learn regressor becomes a causal joint-angle model when
:class:`~skprospective.preprocessing.CausalWindows` turns each sensor sample into the
window of the samples up to it, in a :class:`~sklearn.pipeline.Pipeline`. This example
compares a linear model, a linear SVR, a random forest and the deep
:class:`~skprospective.TaskIncrementalRegressor` on one real activity, split in time
with :func:`~skprospective.evaluation.split_task`.
"""

import matplotlib.pyplot as plt
import numpy as np
from sklearn.ensemble import RandomForestRegressor
from sklearn.linear_model import Ridge
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import LinearSVR

from skprospective import TaskIncrementalRegressor
from skprospective.datasets import load_opencap_activities, residual_limb
from skprospective.evaluation import split_task
from skprospective.metrics import r2, rmse
from skprospective.preprocessing import CausalWindows

# %%
# Sit-to-stand trials of the bundled OpenCap set, right knee angle from the residual
# body of a transfemoral amputee, at 50 Hz. The last 30 % of the samples (in time) is
# the test set; ``sequence`` keeps windows inside their trial.
gait = residual_limb(load_opencap_activities(tasks="coarse", target="knee_angle_r"),
                     target="knee_angle_r", level="transfemoral", resample_to=50)
rows = gait.task == "sit_to_stand"
X, y = gait.data.to_numpy()[rows], np.asarray(gait.target, dtype=float)[rows]
X_train, y_train, X_test, y_test, seq_train, seq_test = split_task(
    X, y, sequence=gait.sequence[rows], test_size=0.3)

# %%
# One window length for every model. The pipelines get ``sequence`` through metadata
# routing only when it is enabled; here the windows of the concatenated trials simply
# run on, which matters for the first few samples of each trial only.
window = 8
models = {
    "ridge": make_pipeline(CausalWindows(window=window), StandardScaler(), Ridge(alpha=1.0)),
    "linear SVR": make_pipeline(CausalWindows(window=window), StandardScaler(),
                                LinearSVR(C=0.1, max_iter=5000, random_state=0)),
    "random forest": make_pipeline(CausalWindows(window=window),
                                   RandomForestRegressor(n_estimators=20, max_features=0.1,
                                                         min_samples_leaf=5, n_jobs=1,
                                                         random_state=0)),
    "TCN (deep)": TaskIncrementalRegressor(window=window, max_epochs=10, min_steps=0,
                                           random_state=0),
}
predictions, scores = {}, {}
for name, model in models.items():
    if isinstance(model, TaskIncrementalRegressor):
        model.fit(X_train, y_train, sequence=seq_train)
        predictions[name] = model.predict(X_test, sequence=seq_test)
    else:
        model.fit(X_train, y_train)
        predictions[name] = model.predict(X_test)
    scores[name] = (r2(y_test, predictions[name]), rmse(y_test, predictions[name]))
    print(f"{name:>14}: R² {scores[name][0]:.3f}  RMSE {scores[name][1]:.2f} deg")

# %%
# Left: the recorded knee angle of the test samples and each model's prediction;
# where the curves leave the black one, that model misses the knee's flexion during
# standing up and sitting down. Right: held-out RMSE per model (lower is better).
time = np.arange(len(y_test)) / gait.sampling_rate
fig, (ax, bars) = plt.subplots(1, 2, figsize=(11, 3.6), width_ratios=[2.2, 1])
ax.plot(time, y_test, color="black", lw=2, label="recorded")
for name, pred in predictions.items():
    ax.plot(time, pred, lw=1, label=name)
ax.set_xlabel("time in the held-out sit-to-stand samples (s)")
ax.set_ylabel("knee flexion (deg)")
ax.legend(fontsize=8, ncols=2)
names = list(scores)
bars.barh(names, [scores[n][1] for n in names], color="tab:gray")
bars.set_xlabel("held-out RMSE (deg)")
bars.invert_yaxis()
fig.suptitle("Sit-to-stand: classic baselines and the deep estimator on one window length")
fig.tight_layout()
plt.show()
