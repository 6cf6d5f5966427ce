"""
A device artifact: export, check and stream a small ONNX model
===============================================================

:func:`~skprospective.save_model` writes the whole training state (the rehearsal
buffer, the strategy, the history), so that the model can keep learning. A device needs
much less: :func:`~skprospective.deploy.export_model` writes a *device artifact*, one
small file holding the backbone, the chosen task heads, the input and output scaling
and metadata (feature names and order, window, sampling rate, task labels, output names
and units, package version, a content hash), and nothing of the training data.

The artifact's one graph takes raw sensor windows ``(batch, window, n_features)`` and
returns raw joint angles of every task it holds, ``(batch, n_tasks, n_outputs)``. With
``format="onnx"`` it runs with onnxruntime alone (no torch, no scikit-learn, no code
from the file); ``format="pt2"`` writes a :mod:`torch.export` program instead.
:meth:`StreamingPredictor.from_artifact <skprospective.deploy.StreamingPredictor.from_artifact>`
streams either one sample at a time, as the eager estimator does.
"""

import tempfile
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import onnxruntime as ort

from skprospective import TaskIncrementalRegressor, save_model
from skprospective.datasets import load_opencap_activities, residual_limb
from skprospective.deploy import StreamingPredictor, export_model
from skprospective.preprocessing import causal_window_indices

# %%
# A replay model that learns three activities of the bundled OpenCap recordings one
# after the other (right knee angle from a transfemoral user's residual body, 100 Hz).
# Replay keeps a rehearsal buffer of past windows: part of the training state. No mode
# recogniser (``recognizer=None``): an artifact holds the task heads, and the task is
# chosen by the caller.
gait = residual_limb(load_opencap_activities(target="knee_angle_r"),
                     target="knee_angle_r", level="transfemoral")
X, y = gait.data, np.asarray(gait.target, dtype=float).ravel()
task, sequence = np.asarray(gait.task), np.asarray(gait.sequence)
tasks = ["walking", "sit_to_stand", "squat"]
model = TaskIncrementalRegressor(strategy="replay", window=16, max_epochs=4, min_steps=0,
                                 recognizer=None, random_state=0)
train = {"walking": 300, "sit_to_stand": 400, "squat": 400}  # samples of each
for label in tasks:
    rows = np.flatnonzero(task == label)[:train[label]]
    model.partial_fit(X.iloc[rows], y[rows], task=label, sequence=sequence[rows])

# %%
# The training state and the artifact side by side. ``export_model`` returns the
# metadata the artifact records.
folder = Path(tempfile.mkdtemp(prefix="skprospective-artifact-"))
save_model(model, folder / "knee.skp")
meta = export_model(model, folder / "knee.onnx", sampling_rate=gait.sampling_rate,
                    output_names=["knee_angle_r"], units="deg")
sizes = {name: (folder / name).stat().st_size / 1024 for name in ("knee.skp", "knee.onnx")}
print({name: f"{kb:.0f} KB" for name, kb in sizes.items()})
print({k: meta[k] for k in ("tasks", "window", "n_features", "sampling_rate_hz", "units")})
print("input", meta["input"]["shape"], "-> output", meta["output"]["shape"])

# %%
# What a device does: onnxruntime only. The metadata travels inside the file
# (``custom_metadata_map``, keys prefixed ``skprospective.``); the graph takes every
# sample's raw causal window and returns every head's angle at once. They equal
# ``predict`` up to float32 rounding.
session = ort.InferenceSession(str(folder / "knee.onnx"), providers=["CPUExecutionProvider"])
print(sorted(session.get_modelmeta().custom_metadata_map)[:4], "...")
walk, squat = np.flatnonzero(task == "walking")[300:], np.flatnonzero(task == "squat")[600:900]
rows = np.r_[walk, squat]  # held out: never trained on
index = causal_window_indices(len(rows), model.window, sequence[rows])
windows = X.to_numpy(dtype=np.float32)[rows][index]
angles = session.run(["angles"], {"windows": windows})[0]  # (n, 3 tasks, 1 output)
for k, label in enumerate(tasks):
    expected = model.predict(X.iloc[rows], task=label, sequence=sequence[rows])
    print(f"head {label!r}: largest difference from predict "
          f"{np.max(np.abs(angles[:, k, 0] - expected)):.1e} deg")

# %%
# Streaming: one sample in, one angle out, through the same artifact
# (onnxruntime, one thread, preallocated buffers) and through the eager estimator (its
# torch modules, on torch's threads; ``skprospective stream`` uses one). The step time
# of each, over the same samples.
stream = StreamingPredictor.from_artifact(folder / "knee.onnx", task="walking")
eager = StreamingPredictor(model, task="walking")
samples = X.to_numpy()[rows[:300]]
steps = {}
for name, predictor in {"eager estimator": eager, "ONNX artifact": stream}.items():
    out, times = [], []
    for x in samples:
        start = time.perf_counter()
        out.append(predictor.step(x))
        times.append(time.perf_counter() - start)
    steps[name] = np.array(out), 1e6 * np.array(times)
    print(f"{name}: median step {np.median(steps[name][1]):.0f} us "
          f"({predictor.runtime})")

# %%
# Left: the recorded knee angle and each head of the artifact on held-out walking,
# then squat (the head that matches the activity should follow it best; these models
# trained for four epochs only). Right: the time of a streaming step, per runtime
# (machine-dependent; ``benchmarks/deploy`` measures it properly).
fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4), width_ratios=[2.2, 1])
t = np.arange(len(rows)) / gait.sampling_rate
ax.plot(t, y[rows], color="black", lw=2, label="recorded")
for k, label in enumerate(tasks):
    ax.plot(t, angles[:, k, 0], lw=1, label=f"artifact head {label!r}")
ax.axvline(t[len(walk)], color="tab:gray", ls=":")
ax.set_xlabel("time (s): walking, then squat")
ax.set_ylabel("knee angle (deg)")
ax.legend(fontsize=8, loc="upper left")
bx.boxplot([steps[name][1] for name in steps], showfliers=False)
bx.set_xticks([1, 2], list(steps))
bx.set_yscale("log")
bx.set_ylabel("streaming step (µs, log scale)")
bx.set_title("one sample per step", fontsize=10)
fig.tight_layout()
plt.show()
