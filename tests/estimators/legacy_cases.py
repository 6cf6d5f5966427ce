"""Fixed-seed predictions that the architecture refactor must not change.

``legacy_predictions.npz`` beside this file was written by :func:`predictions` at commit
f01fbae (before the estimators were split into a base class and strategies became
estimator-like objects). The cases use only spellings that both versions accept (string
strategy names and ``strategy_params``) and explicit budgets, so a later change of a
default does not change them. Regenerate only on purpose:
``python tests/estimators/legacy_cases.py`` (one torch thread).
"""

import warnings
from pathlib import Path

import numpy as np
import torch

FIXTURE = Path(__file__).with_name("legacy_predictions.npz")

BASE = dict(window=8, max_epochs=2, min_steps=0, batch_size=64, validation_fraction=0.2,
            patience=10,
            rehearsal_size=3000, rehearsal_pool="validation", optimizer="adam", lr=1e-3,
            head_hidden=32, weight_decay=0.0, random_state=0,
            recognizer=None)  # predictions never depend on it; it only costs time
DYNAMICS = {"dynamics_epochs": 2}
#: The rehearsal composition of f01fbae (since then the defaults are "extra"/"responds").
PAPER = {"budget": "shared", "imagine_if": "always"}


def _gait():
    from skprospective.datasets import make_gait_tasks

    bunch = make_gait_tasks(n_tasks=3, n_samples=240, random_state=0)
    return (bunch.data.to_numpy(), np.asarray(bunch.target, dtype=float).ravel(),
            np.asarray(bunch.task), np.asarray(bunch.sequence))


def _cases():
    from skprospective import ProspectiveRehearsalRegressor, TaskIncrementalRegressor

    cases = {}
    for name in ("none", "replay", "ewc", "si", "gem", "pnn", "noise"):
        params = {"budget": "shared"} if name == "noise" else None
        cases[f"incremental_{name}"] = ("incremental", TaskIncrementalRegressor(
            strategy=name, strategy_params=params, **BASE))
    for name in ("prospective", "matched_noise"):
        cases[f"incremental_{name}"] = ("incremental", TaskIncrementalRegressor(
            strategy=name, strategy_params={**DYNAMICS, **PAPER}, **BASE))
    cases["incremental_prospective_h3"] = ("incremental", TaskIncrementalRegressor(
        strategy="prospective", strategy_params={**DYNAMICS, **PAPER, "horizon": 3,
                                                 "dynamics_history": 2}, **BASE))
    cases["prospective_regressor"] = ("incremental", ProspectiveRehearsalRegressor(
        dynamics_epochs=2, horizon=2, imagined_fraction=0.3, **PAPER,
        **{**BASE, "random_state": 1}))
    cases["joint_replay"] = ("joint", TaskIncrementalRegressor(strategy="replay", **BASE))
    cases["joint_prospective"] = ("joint", ProspectiveRehearsalRegressor(
        dynamics_epochs=2, **PAPER, **BASE))
    cases["shared_head_replay"] = ("incremental", TaskIncrementalRegressor(
        strategy="replay", head="shared", **BASE))
    cases["pool_all_replay"] = ("incremental", TaskIncrementalRegressor(
        strategy="replay", **{**BASE, "rehearsal_pool": "all"}))
    cases["sequential_ewc"] = ("joint", TaskIncrementalRegressor(
        strategy="ewc", strategy_params={"ewc_lambda": 50.0}, fit_mode="sequential", **BASE))
    cases["sgd_si"] = ("incremental", TaskIncrementalRegressor(
        strategy="si", **{**BASE, "optimizer": "sgd", "lr": 0.01}))
    cases["lstm_replay"] = ("incremental", TaskIncrementalRegressor(
        strategy="replay", backbone="lstm", backbone_params={"hidden_size": 8}, **BASE))
    cases["mlp_gem"] = ("incremental", TaskIncrementalRegressor(
        strategy="gem", backbone="mlp", backbone_params={"hidden": 16}, **BASE))
    cases["transformer_none"] = ("incremental", TaskIncrementalRegressor(
        strategy="none", backbone="transformer", backbone_params={"d_model": 8, "nhead": 2}, **BASE))
    return cases


def _kinematic_case():
    """Prospective rehearsal through the known kinematics on real OpenCap data."""
    from skprospective import TaskIncrementalRegressor
    from skprospective.datasets import load_opencap_activities, residual_limb
    from skprospective.simulation import KinematicCoupling

    gait = residual_limb(load_opencap_activities(tasks="coarse"), sensors="onboard",
                         resample_to=50)
    coupling = KinematicCoupling(gait)
    est = TaskIncrementalRegressor(strategy="prospective", strategy_params={
        **DYNAMICS, **PAPER, "coupling": coupling, "horizon": 4}, **BASE)
    X = gait.data.to_numpy()
    y = np.asarray(gait.target, dtype=float).ravel()
    task, sequence = np.asarray(gait.task), np.asarray(gait.sequence)
    labels = list(dict.fromkeys(task))[:3]
    for label in labels:
        rows = task == label
        est.partial_fit(X[rows], y[rows], task=label, sequence=sequence[rows])
    return {f"kinematic_prospective_{label}": est.predict(
        X[task == label], task=label, sequence=sequence[task == label]) for label in labels}


def predictions():
    """Name -> predictions of every case (float64 arrays)."""
    X, y, task, sequence = _gait()
    labels = list(dict.fromkeys(task))
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # FutureWarning of strategy_params after the refactor
        with torch.random.fork_rng(devices=[]):
            threads = torch.get_num_threads()
            torch.set_num_threads(1)
            try:
                for name, (mode, est) in _cases().items():
                    if mode == "joint":
                        est.fit(X, y, task=task, sequence=sequence)
                    else:
                        for label in labels:
                            rows = task == label
                            est.partial_fit(X[rows], y[rows], task=label,
                                            sequence=sequence[rows])
                    for label in labels:
                        rows = task == label
                        out[f"{name}_{label}"] = est.predict(X[rows], task=label,
                                                             sequence=sequence[rows])
                out.update(_kinematic_case())
            finally:
                torch.set_num_threads(threads)
    return out


if __name__ == "__main__":
    result = predictions()
    np.savez_compressed(FIXTURE, **result)
    print(f"wrote {len(result)} arrays to {FIXTURE}")
