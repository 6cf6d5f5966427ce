"""
Streaming joint commands onto a CAN bus
=======================================

The deployment chain of :mod:`skprospective.deploy`: a
:class:`~skprospective.deploy.StreamingPredictor` turns one sensor sample into one joint
angle, a :class:`~skprospective.deploy.SafetyLimiter` keeps every command inside the
joint's range and rate limits (and holds when a prediction is not finite), and a
:class:`~skprospective.deploy.CANExporter` encodes it with the shipped DBC and sends
it; :func:`~skprospective.deploy.run_stream` drives the chain at a fixed rate.

The bus here is python-can's ``virtual`` interface: a real bus inside this process,
so a :class:`~skprospective.deploy.CANReceiver` on the same channel receives every
frame, checks its checksum and rolling counter, and decodes it, as a device would.
On a device the same code takes ``interface="socketcan", channel="can0"``.
"""

import tempfile
from pathlib import Path

import can
import matplotlib.pyplot as plt
import numpy as np

from skprospective import TaskIncrementalRegressor
from skprospective.datasets import load_opencap_activities, residual_limb
from skprospective.deploy import (
    CANExporter,
    CANReceiver,
    SafetyLimiter,
    StreamingPredictor,
    export_model,
    run_stream,
)
from skprospective.evaluation import split_task

# %%
# A knee model for walking, at the recording's 100 Hz.
gait = residual_limb(load_opencap_activities(tasks="coarse", target="knee_angle_r"),
                     target="knee_angle_r", level="transfemoral")
rows = gait.task == "walking"
X_train, y_train, X_test, y_test, s_train, s_test = split_task(
    gait.data.to_numpy()[rows], np.asarray(gait.target, dtype=float)[rows],
    sequence=gait.sequence[rows], test_size=0.3)
model = TaskIncrementalRegressor(window=16, max_epochs=8, min_steps=0, random_state=0)
model.fit(X_train, y_train, sequence=s_train)

# %%
# Two seconds of held-out samples, with a sensor dropout (NaN) in the middle, streamed
# at 100 Hz. The limiter allows 0 to 60 degrees of flexion and 300 deg/s.
samples = X_test[:200].copy()
samples[90:95] = np.nan
rate = 100.0
# The device runs the exported artifact (ONNX, onnxruntime), not the training state.
artifact = Path(tempfile.mkdtemp(prefix="skprospective-")) / "knee.onnx"
export_model(model, artifact, sampling_rate=rate)
predictor = StreamingPredictor.from_artifact(artifact)
raw = np.array([predictor.step(x) for x in samples])
predictor.reset()
limiter = SafetyLimiter(lower=0.0, upper=60.0, max_rate=300.0, rate_hz=rate,
                        initial=float(y_test[0]), watchdog_timeout=0.1)
log = Path(tempfile.mkdtemp(prefix="skprospective-can-")) / "walk.blf"
receiver = CANReceiver(signals=["KneeAngle"], channel="gallery-demo")  # before sending
with CANExporter(signals=["KneeAngle"], channel="gallery-demo", log_file=log) as exporter:
    report = run_stream(predictor, limiter, exporter, samples, rate_hz=rate)
frames = receiver.receive_all(timeout=0.2)
receiver.close()
print(report)
print(f"received {len(frames)} frames, checksum errors "
      f"{sum(not f.checksum_ok for f in frames)}, counter gaps "
      f"{sum(not f.counter_ok for f in frames[1:])}")
with can.LogReader(log) as reader:
    print(f"{sum(1 for _ in reader)} frames in the log {log.name}")

# %%
# The knee command at every tick: the model's raw prediction (grey; missing where the
# window holds a NaN sample), what the device received after the limiter and the
# 0.01-degree CAN encoding (blue), and the recording (black). Look at the flat top where
# the limiter clamps the swing-phase peak to 60 degrees, and at the hold during the
# dropout, where the raw prediction is not a number.
time = np.arange(len(samples)) / rate
received_time = np.array([f.timestamp for f in frames]) - frames[0].timestamp
received = np.array([f.values[0] for f in frames])
fig, ax = plt.subplots(figsize=(10, 4))
ax.plot(time, y_test[: len(samples)], color="black", lw=2, label="recorded knee angle")
ax.plot(time, raw, color="tab:gray", label="raw prediction")
ax.step(received_time, received, where="post", color="tab:blue",
        label="received on the bus (limited)")
ax.axhline(60.0, color="tab:red", ls=":", label="limiter range 0-60 deg")
ax.axhline(0.0, color="tab:red", ls=":")
ax.axvspan(90 / rate, 95 / rate, color="tab:orange", alpha=0.3, label="sensor dropout")
ax.set_xlabel("time (s)")
ax.set_ylabel("knee flexion command (deg)")
ax.legend(fontsize=8, loc="upper right")
fig.tight_layout()
plt.show()
