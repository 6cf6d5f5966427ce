"""
Distribution shift: JS distance against the gain in R²
======================================================

Dey et al. (TMLR 2025) report that prospective rehearsal helps most where the test
data differ most from the training data. :func:`~skprospective.evaluation.js_distance`
measures that difference per task (the Jensen-Shannon distance between the training
and test inputs, per channel, averaged), and
:func:`~skprospective.evaluation.shift_trend` fits the trend of the R² difference
between two models against it; :func:`~skprospective.evaluation.plot_shift_trend`
draws it. Here the two models are prospective rehearsal and conventional replay,
learning the seven bundled OpenCap activities one after another.
"""

import matplotlib.pyplot as plt
import numpy as np

from skprospective import TaskIncrementalRegressor
from skprospective.datasets import load_opencap_activities, residual_limb
from skprospective.evaluation import js_distance, plot_shift_trend, shift_trend, task_stream
from skprospective.metrics import r2

gait = residual_limb(load_opencap_activities(target="knee_angle_r"), target="knee_angle_r",
                     level="transfemoral", resample_to=50)
stream = task_stream(gait.data.to_numpy(), np.asarray(gait.target, dtype=float),
                     gait.task, gait.sequence, test_size=0.3)
print("tasks in order:", list(stream))

# %%
# Learn the seven tasks in order with both strategies.
models = {name: TaskIncrementalRegressor(strategy=name, window=16, max_epochs=4, min_steps=0,
                                         random_state=0)
          for name in ("prospective", "replay")}
for task, (X_train, y_train, _, _, s_train, _) in stream.items():
    for model in models.values():
        model.partial_fit(X_train, y_train, task=task, sequence=s_train)

# %%
# Per task: the shift between its training and test inputs, and the R² difference.
js, delta = [], []
for task, (X_train, _, X_test, y_test, _, s_test) in stream.items():
    js.append(js_distance(X_train, X_test))
    scores = {name: r2(y_test, model.predict(X_test, task=task, sequence=s_test))
              for name, model in models.items()}
    delta.append(scores["prospective"] - scores["replay"])
    print(f"{task:>20}: JS {js[-1]:.3f}  ΔR² {delta[-1]:+.3f}")
trend = shift_trend(js, delta)
print(f"slope {trend.slope:+.3f} per unit JS distance, r = {trend.rvalue:.2f}, "
      f"p = {trend.pvalue:.2f}")

# %%
# Each point is a task: horizontal, how far its test inputs lie from its training
# inputs; vertical, prospective rehearsal's R² minus replay's on it, after all seven
# tasks. The line is the least-squares trend: a rising line would say the benefit
# grows with the shift. With seven tasks of one subject and a small training budget,
# read the slope together with its p-value.
fig, ax = plt.subplots(figsize=(6.5, 4.2))
plot_shift_trend(js, delta, labels=list(stream), ax=ax)
ax.axhline(0, color="gray", lw=0.8)
ax.set_xlabel("JS distance, training vs test inputs (0 = same, 1 = disjoint)")
ax.set_ylabel("ΔR² = prospective − replay")
ax.set_title(f"Shift trend: slope {trend.slope:+.2f}, p = {trend.pvalue:.2f}")
fig.tight_layout()
plt.show()
