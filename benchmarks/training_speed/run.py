"""Training wall time of ``partial_fit`` against a plain torch loop, and predict latency.

Same network (a ``MultiTaskNet`` with the default 3-block TCN), same data (one EPIC
treadmill speed when ``../shared`` is there, else the bundled OpenCap sit-to-stand trials),
same optimiser, batch size and number of epochs, a validation pass every epoch in both,
one torch thread, measured in one run. Writes ``results.md`` (the tables) and
``results.json`` (every number, every repeat) to ``--out``, by default beside this file.
The EPIC data has no licence; it is read from ``../shared/datasets`` and never copied into
the repository.

Run: ``python benchmarks/training_speed/run.py [--data PATH] [--out DIR]``
"""

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
import torch
from skorch.callbacks import EarlyStopping
from skorch.dataset import Dataset
from skorch.helper import predefined_split

from skprospective import TaskIncrementalRegressor
from skprospective._provenance import code_revision
from skprospective.estimators._engine import _TrainingNet
from skprospective.nn import MultiTaskNet, TCNBackbone
from skprospective.preprocessing import causal_windows
from skprospective.strategies import FineTuning

HERE = Path(__file__).resolve().parent
EPIC = Path(os.environ.get(
    "SKPROSPECTIVE_SHARED_DATASETS", HERE.parents[2] / "shared" / "datasets"
)) / "epic-oa08-treadmill-speeds"
EPOCHS, BATCH, WINDOW, REPEATS = 10, 100, 32, 3
EVERY_POSITION = "plain torch loop, TCN at every window position (before the crop)"


def load(epic=EPIC):
    """One EPIC speed if the shared folder is there, else the bundled OpenCap sit-to-stand."""
    if epic.is_dir():
        from skprospective.datasets import load_epic_treadmill

        b = load_epic_treadmill(epic)
        rows = b.task == "speed_0.8"
        return "EPIC OA08 speed 0.8 m/s", b.data[rows].to_numpy(), np.asarray(b.target[rows])
    from skprospective.datasets import load_opencap_activities, residual_limb

    b = residual_limb(load_opencap_activities(target="knee_angle_r"), target="knee_angle_r",
                      level="transfemoral")
    rows = b.task == "sit_to_stand"
    return "OpenCap sit-to-stand", b.data[rows].to_numpy(), np.asarray(b.target[rows])


def tensors(X, y):
    n_train = len(X) - int(round(0.2 * len(X)))
    mean, std = X[:n_train].mean(0), X[:n_train].std(0) + 1e-12
    w = torch.as_tensor(causal_windows((X - mean) / std, WINDOW), dtype=torch.float32)
    t = torch.as_tensor(((y - y[:n_train].mean()) / y[:n_train].std())[:, None], dtype=torch.float32)
    return w[:n_train], t[:n_train], w[n_train:], t[n_train:]


class EveryPositionTCN(TCNBackbone):
    """The TCN as it was before the receptive-field crop: every window position computed."""

    forward = TCNBackbone._every_position


def new_module(n_features, backbone=TCNBackbone):
    torch.manual_seed(0)
    net = MultiTaskNet(backbone(n_features, WINDOW), n_outputs=1)
    net.add_task()
    return net


def plain_loop(n_features, wt, yt, wv, yv, backbone=TCNBackbone):
    net = new_module(n_features, backbone)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    task_t = torch.zeros(len(wt), dtype=torch.long)
    task_v = torch.zeros(len(wv), dtype=torch.long)
    loss_fn = torch.nn.MSELoss()
    start = time.perf_counter()
    for _ in range(EPOCHS):
        net.train()
        order = torch.randperm(len(wt))
        for s in range(0, len(wt), BATCH):
            b = order[s : s + BATCH]
            opt.zero_grad()
            loss = loss_fn(net(wt[b], task_t[b]), yt[b])
            loss.backward()
            opt.step()
        net.eval()
        with torch.no_grad():
            for s in range(0, len(wv), BATCH):
                loss_fn(net(wv[s : s + BATCH], task_v[s : s + BATCH]), yv[s : s + BATCH]).item()
    return time.perf_counter() - start


def skorch_default_loader(n_features, wt, yt, wv, yv):
    """skorch with its default DataLoader (sample-by-sample collation), for reference."""
    net = _TrainingNet(
        module=new_module(n_features), criterion=torch.nn.MSELoss, optimizer=torch.optim.Adam,
        lr=1e-3, batch_size=BATCH, max_epochs=EPOCHS, iterator_train__shuffle=True,
        train_split=predefined_split(Dataset({"windows": wv, "task": torch.zeros(len(wv), dtype=torch.long)}, yv)),
        callbacks=[EarlyStopping(patience=EPOCHS + 1, load_best=True, sink=lambda *a: None)],
        verbose=0,
    )
    start = time.perf_counter()
    net.fit({"windows": wt, "task": torch.zeros(len(wt), dtype=torch.long)}, yt)
    return time.perf_counter() - start


def ours(X, y):
    # min_steps=0: exactly EPOCHS epochs, the plain loop's number of steps.
    est = TaskIncrementalRegressor(strategy=FineTuning(), window=WINDOW, max_epochs=EPOCHS,
                                   patience=EPOCHS + 1, batch_size=BATCH, min_steps=0,
                                   weight_decay=0.0, random_state=0)  # as the plain loop
    start = time.perf_counter()
    est.partial_fit(X, y)
    return time.perf_counter() - start, est


def latency(fn, n=300):
    for _ in range(20):
        fn()
    times = []
    for _ in range(n):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return np.median(times) * 1e6, np.percentile(times, 99) * 1e6


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=EPIC,
                        help="EPIC OA08 folder; the bundled OpenCap data if it is missing")
    parser.add_argument("--out", type=Path, default=HERE,
                        help="folder for results.json and results.md")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    name, X, y = load(args.data)
    wt, yt, wv, yv = tensors(X, y)
    n_features = X.shape[1]
    ours(X[:300], y[:300])  # warm up imports and torch's first-optimizer cost for everyone
    rows = {"plain torch loop": [], "TaskIncrementalRegressor.partial_fit": [],
            "skorch default DataLoader": [], EVERY_POSITION: []}
    for _ in range(REPEATS):  # interleaved, so load drifts hit every variant alike
        rows["plain torch loop"].append(plain_loop(n_features, wt, yt, wv, yv))
        rows[EVERY_POSITION].append(plain_loop(n_features, wt, yt, wv, yv, EveryPositionTCN))
        seconds, est = ours(X, y)
        rows["TaskIncrementalRegressor.partial_fit"].append(seconds)
        rows["skorch default DataLoader"].append(skorch_default_loader(n_features, wt, yt, wv, yv))
    best = {k: min(v) for k, v in rows.items()}
    base = best["plain torch loop"]
    module = est.inference_module()
    window = torch.as_tensor(X[:WINDOW][None], dtype=torch.float32)
    with torch.inference_mode():
        fwd = latency(lambda: module(window))
    pred = latency(lambda: est.predict(X[:WINDOW]), n=200)
    lines = [
        "# Training and prediction speed (one run, one torch thread)",
        "",
        f"Data: {name}, {len(wt)} training and {len(wv)} validation windows of {WINDOW} x "
        f"{n_features}; {EPOCHS} epochs, batch {BATCH}, Adam lr 1e-3, validation every epoch; "
        f"best of {REPEATS} interleaved repeats.",
        "",
        "| training | seconds | ratio to plain torch |",
        "| --- | --- | --- |",
        *[f"| {k} | {v:.2f} | {v / base:.2f} |" for k, v in best.items()],
        "",
        "| prediction | median (µs) | p99 (µs) |",
        "| --- | --- | --- |",
        f"| `inference_module` forward, one window | {fwd[0]:.0f} | {fwd[1]:.0f} |",
        f"| `predict` on {WINDOW} samples (validation, windowing, {WINDOW} windows) | "
        f"{pred[0]:.0f} | {pred[1]:.0f} |",
        "",
        "`partial_fit` includes input validation, standardisation, windowing, building the "
        "skorch net and early-stopping bookkeeping (best weights copied on every improvement). "
        "The last row is the same plain loop with the TCN computing every position of the "
        "window, as it did before it computed only the positions its receptive field reaches "
        "(the same features and gradients, `tests/nn/test_tcn.py`).",
    ]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.md").write_text("\n".join(lines) + "\n")
    (args.out / "results.json").write_text(json.dumps({
        "setup": {"data": name, "n_train_windows": len(wt), "n_validation_windows": len(wv),
                  "window": WINDOW, "n_features": n_features, "epochs": EPOCHS,
                  "batch": BATCH, "optimizer": "adam", "lr": 1e-3, "repeats": REPEATS,
                  "torch_threads": 1},
        "training_seconds": rows,
        "best_seconds": best,
        "prediction_us": {"inference_module_forward_one_window": {"median": fwd[0], "p99": fwd[1]},
                          f"predict_{WINDOW}_samples": {"median": pred[0], "p99": pred[1]}},
        "machine": {"python": platform.python_version(), "torch": torch.__version__,
                    "cpu_count": os.cpu_count(), "revision": code_revision(HERE)},
    }, indent=2) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
