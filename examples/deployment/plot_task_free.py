"""
Task-free inference: recognise the mode and switch heads over time
====================================================================

A model that learned two locomotion modes one after the other predicts a stream in which the
modes alternate, without being told which mode is which. Its mode recogniser gives a
probability per window; :func:`~skprospective.deploy.decide_modes` turns them into switches
(probability at least 0.8 for 0.1 s, the recogniser read every 30 ms), and each sample goes
to the head of the mode in force. The figure shows the recognised mode over time, the
switches, and the predicted angle beside the true one and the oracle (told the true mode).
"""

import matplotlib.pyplot as plt
import numpy as np

from skprospective import TaskIncrementalRegressor
from skprospective.deploy import decide_modes
from skprospective.evaluation import mode_metrics, stitch_stream, task_stream
from skprospective.metrics import r2

# %%
# Two modes, 100 Hz: slow and fast gait-like oscillations. A sensor's level differs
# between them (as a load cell's would), which is what the recogniser can use.
rate = 100
t = np.arange(2400) / rate
task = np.repeat(["slow", "fast"], 1200)
phase = 2 * np.pi * t * np.where(task == "slow", 0.8, 1.8)
X = np.c_[np.sin(phase), np.cos(phase), np.where(task == "slow", -1.0, 1.0)]
y = 30 * np.sin(phase + np.where(task == "slow", 0.4, 1.2))
stream = task_stream(X, y, task)

est = TaskIncrementalRegressor(window=16, max_epochs=15, min_steps=0, random_state=0)
for label, (X_tr, y_tr, _, _, s_tr, _) in stream.items():
    est.partial_fit(X_tr, y_tr, task=label, sequence=s_tr)

# %%
# The held-out parts, stitched twice over into one stream with three changes of mode.
X_s, y_s, true_mode = stitch_stream(stream, repeats=2)
proba = est.predict_task_proba(X_s)
modes = decide_modes(proba, est.tasks_, rate, threshold=0.8, dwell=0.1)
pred = est.predict(X_s, task=modes)
oracle = est.predict(X_s, task=true_mode)
metrics = mode_metrics(true_mode, modes, rate)
print(f"balanced accuracy {metrics['balanced_accuracy']:.3f}, mean switch delay "
      f"{metrics['mean_switch_delay']:.2f} s, false switches {metrics['false_switches']}")
print(f"R² switched {r2(y_s, pred):.3f}, oracle {r2(y_s, oracle):.3f}")

# %%
time_s = np.arange(len(y_s)) / rate
fig, (ax_p, ax_y) = plt.subplots(2, 1, figsize=(8, 5), sharex=True,
                                 constrained_layout=True)
ax_p.plot(time_s, proba[:, est.tasks_.index("fast")], label="P(fast)")
ax_p.step(time_s, (modes == "fast").astype(float), where="post", label="mode in force")
ax_p.step(time_s, (true_mode == "fast").astype(float), where="post", ls="--",
          label="true mode")
ax_p.set_ylabel("fast (1) / slow (0)")
ax_p.legend(loc="upper left", fontsize=8)
ax_y.plot(time_s, y_s, color="k", lw=1, label="true angle")
ax_y.plot(time_s, oracle, lw=1, label="oracle task")
ax_y.plot(time_s, pred, lw=1, ls="--", label="task-free (switched)")
for change in np.flatnonzero(modes[1:] != modes[:-1]) + 1:
    ax_y.axvline(time_s[change], color="0.6", lw=0.8)
ax_y.set_xlabel("time (s)")
ax_y.set_ylabel("joint angle (deg)")
ax_y.legend(loc="upper left", fontsize=8)
fig.suptitle("Task-free prediction: grey lines mark the head switches")
plt.show()

# %%
# On the device the streaming predictor does the same, one sample at a time: every head
# on the current window, the recogniser every 30 ms (one sample in three here), then the
# switcher's decision (the same threshold, dwell and period). Its commands are the batch
# decisions' predictions, and each CAN frame it sends carries ``predictor.mode`` and
# ``predictor.confidence``.
from skprospective.deploy import StreamingPredictor  # noqa: E402

device = StreamingPredictor(est, task="auto",
                            switcher={"sample_rate": rate, "threshold": 0.8, "dwell": 0.1})
online, online_modes = [], []
for x in X_s:
    online.append(device.step(x))
    online_modes.append(device.mode)
print(f"streamed modes equal the batch decisions: {online_modes == list(modes)}; largest "
      f"command difference {np.max(np.abs(np.array(online) - pred)):.1e} deg; last mode "
      f"{device.mode!r} at confidence {device.confidence:.2f}")
