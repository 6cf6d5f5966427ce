"""The closed-loop study: which rehearsal keeps a device's own feedback loop stable?

Task-incremental learning on the bundled OpenCap activities (right ankle of a transtibial
prosthesis; walking, sit-to-stand, squat, drop jump; the last trial of each task held out)
with the device-side sensors of :func:`~skprospective.datasets.residual_limb`, in two
sensing scenarios (``"full"``: the residual body plus the prosthetic foot IMU; ``"onboard"``:
only what the prosthesis carries). Every model is evaluated open loop (recorded windows)
and closed loop: 40-step rollouts in which each prediction is fed through the plant into
the next input, on the nominal plant (:class:`~skprospective.simulation.KinematicCoupling`, the one the recording came
from) and on a mismatched one (:class:`~skprospective.simulation.MismatchedPlant`: gain, mounting offset, noise,
actuation delay and lag the imagination never saw).
"""

import time
import warnings

import numpy as np
import pandas as pd
from joblib import Parallel, delayed

from ..simulation import KinematicCoupling, MismatchedPlant, StructuredCoupling, closed_loop

__all__ = ["DEFAULT_MISMATCH", "closed_loop_models", "closed_loop_study"]

#: The mismatched evaluation plant (see :class:`~skprospective.simulation.MismatchedPlant`): 10 % transmission
#: error, a 2 degree mounting offset, 0.5 (deg, deg/s) sensor noise, one extra sample of
#: actuation delay and a 30 ms actuator lag.
DEFAULT_MISMATCH = {"gain": 0.9, "offset": 2.0, "noise": 0.5, "delay": 1, "lag": 0.03}

#: Rollout length, segments per held-out trial, rate of the study.
HORIZON, N_SEGMENTS, RATE = 40, 20, 50


def load_scenario(sensing, rate=RATE):
    """Device-sensor data of one scenario, and the held-out mask (last trial of each task)."""
    from ..datasets import load_opencap_activities, residual_limb

    bunch = residual_limb(load_opencap_activities(tasks="coarse"), target="ankle_angle_r",
                          level="transtibial", sensors=sensing, device_sensors=True,
                          resample_to=rate)
    test = np.zeros(len(bunch.data), dtype=bool)
    for task in bunch.task_names:
        trials = list(dict.fromkeys(bunch.sequence[bunch.task == task]))
        test |= bunch.sequence == trials[-1]
    return bunch, test


def device_channels(bunch):
    """The input columns that follow the command (encoder, device segment IMU)."""
    device = bunch.device
    moved = (np.abs(device.gain).sum(1) > 0) | (np.abs(device.velocity_gain).sum(1) > 0)
    return [name for name, m in zip(device.feature_names, moved) if m]


#: How the learned-g variants of :func:`closed_loop_models` train and use ``g``, fixed
#: before any result was seen: an ensemble of 5 members whose rollouts stop where the
#: members' spread exceeds half a (standardised) feature sd.
ENSEMBLE = {"n_dynamics": 5, "max_disagreement": 0.5}

COUPLINGS = ("kinematic", "structured", "g", "g-rollout", "g-ensemble")


def closed_loop_models(horizons=(1, 10), couplings=("kinematic", "g", "structured")):
    """The study's models: name -> (strategy name, strategy parameters).

    How the imagination is driven (``couplings``):

    - ``"kinematic"``: the plant's own kinematics (exact knowledge of the nominal plant);
    - ``"structured"``: a :class:`~skprospective.simulation.StructuredCoupling` learned
      from each task's recordings, knowing only which channels are the device's;
    - ``"g"``: the paper's learned dynamics model, one-step loss;
    - ``"g-rollout"``: the same ``g`` trained with a rollout loss over the horizon it is
      used at (``dynamics_rollout=H``), so that imagined trajectories drift less;
    - ``"g-ensemble"``: an ensemble of 5 ``g`` whose rollouts stop where the members'
      spread exceeds half a standardised feature sd (the imagined state has left the
      data; Chua et al., 2018).

    Each beside its matched-noise control.

    Parameters
    ----------
    horizons : tuple of int, default=(1, 10)
        Imagination horizons.
    couplings : tuple of str, default=("kinematic", "g", "structured")
        Any of ``"kinematic"``, ``"structured"``, ``"g"``, ``"g-rollout"`` and
        ``"g-ensemble"``.

    Returns
    -------
    models : dict
        ``"none"``, ``"replay"`` and, per coupling and horizon, ``"prospective <coupling>
        H<h>"`` and ``"matched noise <coupling> H<h>"``.

    Raises
    ------
    ValueError
        On an unknown coupling.

    Examples
    --------
    >>> from skprospective.evaluation import closed_loop_models
    >>> sorted(closed_loop_models(horizons=(10,), couplings=("kinematic",)))
    ['matched noise kinematic H10', 'none', 'prospective kinematic H10', 'replay']
    >>> closed_loop_models(horizons=(10,), couplings=("g-rollout",))["prospective g-rollout H10"]
    ('prospective', {'horizon': 10, 'dynamics_rollout': 10})
    """
    unknown = [c for c in couplings if c not in COUPLINGS]
    if unknown:
        raise ValueError(f"Unknown coupling(s) {unknown}; choose from {list(COUPLINGS)}.")
    models = {"none": ("none", {}), "replay": ("replay", {})}
    for coupling in couplings:
        for h in horizons:
            params = {"horizon": h} if h > 1 else {}
            if coupling in ("kinematic", "structured"):
                params["coupling"] = coupling
            elif coupling == "g-rollout":
                params["dynamics_rollout"] = h
            elif coupling == "g-ensemble":
                params.update(ENSEMBLE)
            models[f"prospective {coupling} H{h}"] = ("prospective", params)
            models[f"matched noise {coupling} H{h}"] = ("matched_noise", dict(params))
    return models


def command_limits(y_train):
    """The joint's range of motion: the training range widened by 10 % on each side."""
    low, high = float(np.min(y_train)), float(np.max(y_train))
    margin = 0.1 * (high - low)
    return low - margin, high + margin


def _job(sensing, seed, models, estimator_params, plants, rate, horizon, n_segments):
    from ..estimators import TaskIncrementalRegressor
    from ..strategies import STRATEGIES

    bunch, test = load_scenario(sensing, rate)
    X, y = bunch.data.to_numpy(), bunch.target.to_numpy()
    task, sequence = np.asarray(bunch.task), np.asarray(bunch.sequence)
    nominal = KinematicCoupling(bunch)
    plants = {name: nominal if params is None else
              MismatchedPlant(bunch, random_state=seed, **params)
              for name, params in plants.items()}
    first = (task == bunch.task_names[0]) & ~test
    structured = StructuredCoupling(device_channels(bunch)).fit(
        bunch.data[first], y[first], sequence[first])
    couplings = {"kinematic": nominal, "structured": structured}
    limits = command_limits(y[~test])
    rows, curves = [], []
    for name, (strategy, params) in models.items():
        params = {k: couplings[v] if k == "coupling" else v for k, v in params.items()}
        est = TaskIncrementalRegressor(strategy=STRATEGIES[strategy](**params),
                                       random_state=seed, **estimator_params)
        start = time.perf_counter()
        for label in bunch.task_names:
            fit_rows = (task == label) & ~test
            est.partial_fit(X[fit_rows], y[fit_rows], task=label, sequence=sequence[fit_rows])
        seconds = time.perf_counter() - start
        # How the imagination responds to the command (the kinematic coupling's is the
        # true one), and whether each task imagined at all (imagine_if="responds").
        sensitivity = getattr(est.strategy_, "dynamics_sensitivity_", {})
        responds = getattr(est.strategy_, "responds_", {})
        for plant_name, plant in plants.items():
            for i, label in enumerate(bunch.task_names):
                eval_rows = test & (task == label)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", UserWarning)  # feature-name notes
                    result = closed_loop(est, X[eval_rows], y[eval_rows], plant, task=label,
                                         sequence=sequence[eval_rows], horizon=horizon,
                                         n_segments=n_segments, random_state=1000 * seed + i,
                                         command_limits=limits)
                s = result.summary()
                rows.append({"sensing": sensing, "plant": plant_name, "model": name,
                             "seed": seed, "task": label, "open_r2": s["open_loop_r2"],
                             "closed_r2": s["r2"], "open_rmse": s["open_loop_rmse"],
                             "closed_rmse": s["rmse"],
                             "divergence_steps": s["divergence_steps"],
                             "train_seconds": seconds,
                             "angle_gain": (sensitivity[label].gain if label in sensitivity
                                            else np.nan),
                             "imagines": float(responds[i]) if i in responds else np.nan})
                curves.append({"sensing": sensing, "plant": plant_name, "model": name,
                               "seed": seed, "task": label,
                               "closed": result.error_by_step.tolist(),
                               "open": result.open_loop_error_by_step.tolist()})
    return rows, curves


def closed_loop_study(*, seeds=range(10), sensing=("onboard", "full"), models=None,
                      estimator_params=None, max_epochs=None, mismatch=None, plants=None,
                      rate=RATE, horizon=HORIZON, n_segments=N_SEGMENTS, n_jobs=None,
                      progress=True):
    """Train every model per sensing scenario and seed; score it open and closed loop.

    Parameters
    ----------
    seeds : iterable of int, default=range(10)
        One training of every model per seed and scenario.
    sensing : tuple of {"onboard", "full"}, default=("onboard", "full")
        Sensor scenarios of :func:`~skprospective.datasets.residual_limb`.
    models : dict, default=None
        Name -> (strategy name, strategy parameters), as :func:`closed_loop_models`
        returns (its default). ``"coupling": "kinematic"`` or ``"structured"`` stand for
        the scenario's couplings.
    estimator_params : dict, default=None
        Parameters of every :class:`~skprospective.TaskIncrementalRegressor` (default: its
        defaults, without the mode recogniser unless ``"recognizer"`` is given).
    max_epochs : int, default=None
        Shortcut for ``estimator_params["max_epochs"]`` and ``["min_steps"] = 0``: a
        reduced budget in epochs alone (unless ``estimator_params`` names ``min_steps``).
    mismatch : dict, default=None
        Parameters of the mismatched plant (default :data:`DEFAULT_MISMATCH`).
    plants : dict, default=None
        Evaluation plants, name -> :class:`~skprospective.simulation.MismatchedPlant`
        parameters, or None for the nominal plant. Default: ``{"nominal": None,
        "mismatched": mismatch}``. Each mismatch alone (e.g. ``{"gain 1.1": {"gain":
        1.1}}``) tells which one a model is sensitive to.
    rate : float, default=50
        Sampling rate the recordings are resampled to (Hz).
    horizon, n_segments : int, default=40, 20
        Rollout length (steps) and rollouts per held-out trial.
    n_jobs : int, default=None
        Parallel (scenario, seed) jobs on the active joblib backend.
    progress : bool, default=True
        A tqdm bar over the jobs.

    Returns
    -------
    frame : pandas.DataFrame
        One row per (sensing, plant, model, seed, task) with ``open_r2``, ``closed_r2``,
        ``open_rmse``, ``closed_rmse`` (deg), ``divergence_steps`` (first step with an
        error above half the target's sd; ``horizon`` when never) and ``train_seconds``
        (of the model, on that seed and scenario). ``frame.attrs["curves"]`` holds the
        RMSE by rollout step of every row; ``frame.attrs["setup"]`` the configuration.

    Examples
    --------
    >>> from skprospective.evaluation import closed_loop_models, closed_loop_study
    >>> models = {k: v for k, v in closed_loop_models(horizons=(1,)).items()
    ...           if k in ("replay", "prospective kinematic H1")}
    >>> frame = closed_loop_study(seeds=[0], sensing=("onboard",), models=models, max_epochs=1,
    ...                           n_segments=2, progress=False)  # doctest: +SKIP
    >>> sorted(frame["plant"].unique())  # doctest: +SKIP
    ['mismatched', 'nominal']
    """
    models = closed_loop_models() if models is None else dict(models)
    estimator_params = dict(estimator_params or {})
    # Every rollout is told its task: a mode recogniser would only cost training time (it
    # draws from its own random stream, so the regression is the same without it).
    estimator_params.setdefault("recognizer", None)
    if max_epochs is not None:
        estimator_params["max_epochs"] = max_epochs
        estimator_params.setdefault("min_steps", 0)
    mismatch = dict(DEFAULT_MISMATCH if mismatch is None else mismatch)
    plants = ({"nominal": None, "mismatched": mismatch} if plants is None else
              {name: None if p is None else dict(p) for name, p in plants.items()})
    jobs = [(s, int(seed)) for seed in seeds for s in sensing]
    if not jobs:
        raise ValueError("closed_loop_study needs at least one seed and one sensing scenario.")
    outputs = Parallel(n_jobs=n_jobs, return_as="generator_unordered")(
        delayed(_job)(s, seed, models, estimator_params, plants, rate, horizon, n_segments)
        for s, seed in jobs)
    if progress:
        from tqdm.auto import tqdm

        outputs = tqdm(outputs, total=len(jobs), desc="closed-loop jobs", unit="job")
    rows, curves = [], []
    for job_rows, job_curves in outputs:
        rows += job_rows
        curves += job_curves
    keys = ["sensing", "plant", "model", "seed", "task"]
    order = {name: i for i, name in enumerate(models)}
    frame = pd.DataFrame(rows).sort_values(
        keys, key=lambda c: c.map(order) if c.name == "model" else c).reset_index(drop=True)
    frame.attrs["curves"] = curves
    frame.attrs["setup"] = {"rate_hz": rate, "horizon": horizon, "n_segments": n_segments,
                            "mismatch": mismatch, "plants": plants, "estimator_params": estimator_params,
                            "models": {k: [v[0], v[1]] for k, v in models.items()},
                            "target": "ankle_angle_r", "level": "transtibial"}
    return frame
