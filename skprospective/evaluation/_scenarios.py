"""Task streams: a recording split per task in time order, and the project's standard ones.

:func:`task_stream` turns any ``(X, y, task, sequence)`` recording into the stream that
:func:`task_incremental` and :func:`run_grid` take. :func:`benchmark_streams` builds the
scenarios every benchmark and ``skprospective reproduce`` use, one per dataset we hold, so
that a number in one report means the same data, target and split as in another.
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._utils import ordered_unique

__all__ = ["BENCHMARKS", "Benchmark", "benchmark_streams", "task_stream"]


def task_stream(X, y, task, sequence=None, *, order=None, test_size=0.3):
    """A recording as a task stream: each task's last ``test_size`` (in time) held out.

    Parameters
    ----------
    X : array-like of shape (n_samples, n_features)
        Time-ordered sensor samples (a DataFrame keeps its column names).
    y : array-like of shape (n_samples,) or (n_samples, n_outputs)
        Joint angle(s).
    task : array-like of shape (n_samples,)
        Task label of each sample.
    sequence : array-like of shape (n_samples,), default=None
        Trial id of each sample.
    order : list, default=None
        Tasks to keep, in learning order; None keeps every task in order of appearance.
    test_size : float in (0, 1), default=0.3
        Share of each task's samples, taken from its end, held out for testing.

    Returns
    -------
    stream : dict
        Task label -> ``(X_train, y_train, X_test, y_test, sequence_train,
        sequence_test)``, as :func:`task_incremental` takes it.

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective.evaluation import task_stream
    >>> X = np.arange(20.0)[:, None]; task = np.repeat(["walk", "ramp"], 10)
    >>> stream = task_stream(X, X.ravel(), task, test_size=0.2)
    >>> list(stream), stream["ramp"][3].tolist()
    (['walk', 'ramp'], [18.0, 19.0])
    """
    if not 0 < test_size < 1:
        raise ValueError(f"test_size must be in (0, 1), got {test_size}.")
    task = np.asarray(task)
    labels = ordered_unique(task.tolist()) if order is None else list(order)
    unknown = [label for label in labels if not np.any(task == label)]
    if unknown:
        raise ValueError(f"Unknown task(s) {unknown}; the recording has "
                         f"{ordered_unique(task.tolist())}.")
    X_rows = X.iloc if hasattr(X, "iloc") else np.asarray(X)
    y_rows = y.iloc if hasattr(y, "iloc") else np.asarray(y)
    sequence = None if sequence is None else np.asarray(sequence)
    stream = {}
    for label in labels:
        rows = np.flatnonzero(task == label)
        cut = int(round(len(rows) * (1 - test_size)))
        if cut < 1 or cut >= len(rows):
            raise ValueError(f"Task {label!r} has {len(rows)} samples: too few to hold out "
                             f"test_size={test_size} of them.")
        train, test = rows[:cut], rows[cut:]
        stream[label] = (X_rows[train], y_rows[train], X_rows[test], y_rows[test],
                         None if sequence is None else sequence[train],
                         None if sequence is None else sequence[test])
    return stream


@dataclass(frozen=True)
class Benchmark:
    """One standard scenario: which data, target, inputs and task order.

    Parameters
    ----------
    name : str
        Key in :data:`BENCHMARKS`.
    title : str
        One line for reports.
    folder : str or None
        Folder under the shared datasets directory; None for the bundled data.
    licence : str
        The dataset card's licence line, for reports.
    tasks : tuple of str
        Learning order.
    target : str
        The joint angle to predict.
    level : str
        ``residual_limb`` amputation level (what a device there could sense).
    per_subject : bool
        One stream per subject (statistics over subjects) instead of one stream.
    sampling_rate : float
        Hz, after any resampling.
    loader_kwargs : dict
        Extra keyword arguments of the dataset's loader.
    """

    name: str
    title: str
    folder: str
    licence: str
    tasks: tuple
    target: str
    level: str
    per_subject: bool = False
    sampling_rate: float = 100.0
    loader_kwargs: dict = field(default_factory=dict)


_EPIC_TASKS = tuple(f"speed_{s / 10:.1f}" for s in range(3, 13))

#: The standard scenarios, by name.
BENCHMARKS = {
    "opencap": Benchmark(
        "opencap", "OpenCap activities (bundled): 7 activities, right knee of a "
        "transfemoral prosthesis from the residual body, 1 subject, 100 Hz", None,
        "GPL-3.0 repository with a data-sharing addendum; AddBiomechanics data policy "
        "CC BY 4.0 (copy not verified against the SimTK terms)",
        ("walking", "walking_toe_in", "walking_toe_out", "walking_trunk_sway",
         "sit_to_stand", "squat", "drop_jump"), "knee_angle_r", "transfemoral"),
    "epic5": Benchmark(
        "epic5", "EPIC treadmill, 5 speeds (0.4-1.2 m/s): hip angle from the 12 thigh/trunk "
        "IMU channels, 1 subject, ~100 Hz", "epic-oa08-treadmill-speeds",
        "no licence (read from the path, never copied)",
        ("speed_0.4", "speed_0.6", "speed_0.8", "speed_1.0", "speed_1.2"), "Hip Angle", None),
    "epic10": Benchmark(
        "epic10", "EPIC treadmill, all 10 speeds (0.3-1.2 m/s): hip angle from the 12 "
        "IMU channels, 1 subject, ~100 Hz", "epic-oa08-treadmill-speeds",
        "no licence (read from the path, never copied)", _EPIC_TASKS, "Hip Angle", None),
    "cmu": Benchmark(
        "cmu", "CMU locomotion on the CC rig: walk, uneven terrain, run, jump; right knee "
        "of a transfemoral prosthesis from the residual body, 5 subjects, 60 fps",
        "cmu-ccrig-locomotion",
        "CMU: free for research, no resale; the retargeted derivative has no licence "
        "(not verified, read from the path)",
        ("walk", "walk_on_uneven_terrain", "run_jog", "jump_balance"),
        "CC_Base_R_Calf_Xrotation", "transfemoral", sampling_rate=60.0,
        loader_kwargs={"tasks": "grouped"}),
    "hamner": Benchmark(
        "hamner", "Hamner & Delp 2013 running, 4 speeds (2-5 m/s): right knee of a "
        "transfemoral prosthesis from the residual body, 7 subjects (one stream each), "
        "100 Hz", "hamner2013-running-speeds",
        "redistribution not verified (read from the path, never copied)",
        ("run_2.0", "run_3.0", "run_4.0", "run_5.0"), "knee_angle_r", "transfemoral",
        per_subject=True),
}


def _load(benchmark, data_dir):
    from ..datasets import (
        load_cmu_locomotion,
        load_epic_treadmill,
        load_hamner_running,
        load_opencap_activities,
        residual_limb,
    )

    if benchmark.folder is None:
        bunch = load_opencap_activities(target=benchmark.target)
    else:
        if data_dir is None:
            raise ValueError(f"the {benchmark.name!r} benchmark needs data_dir (the folder "
                             f"that holds {benchmark.folder}/).")
        path = Path(data_dir) / benchmark.folder
        if not path.is_dir():
            raise FileNotFoundError(f"{path} not found: the {benchmark.name!r} benchmark needs "
                                    f"the dataset folder {benchmark.folder}/ in {data_dir}.")
        loader = {"epic-oa08-treadmill-speeds": load_epic_treadmill,
                  "cmu-ccrig-locomotion": load_cmu_locomotion,
                  "hamner2013-running-speeds": load_hamner_running}[benchmark.folder]
        bunch = loader(path, target=benchmark.target, **benchmark.loader_kwargs)
    if benchmark.level is not None:
        bunch = residual_limb(bunch, target=benchmark.target, level=benchmark.level)
    return bunch


def benchmark_streams(name, data_dir=None, *, test_size=0.3):
    """The task streams of a standard scenario (see :data:`BENCHMARKS`).

    Parameters
    ----------
    name : {"opencap", "epic5", "epic10", "cmu", "hamner"}
        The scenario.
    data_dir : path-like, default=None
        Folder holding the shared datasets (e.g. ``../shared/datasets``); not needed for
        the bundled ``"opencap"``.
    test_size : float, default=0.3
        Share of each task held out at its end (time order).

    Returns
    -------
    streams : dict of str to dict
        Stream name -> task stream (:func:`task_stream`): one stream named like the
        scenario, or one per subject (``"hamner/subject01"``, ...).

    Raises
    ------
    FileNotFoundError
        If the scenario's folder is not in ``data_dir``.

    Examples
    --------
    >>> from skprospective.evaluation import benchmark_streams
    >>> streams = benchmark_streams("opencap")
    >>> list(streams), list(streams["opencap"])[:2]
    (['opencap'], ['walking', 'walking_toe_in'])
    >>> X_train, y_train, X_test, y_test, seq_train, seq_test = streams["opencap"]["squat"]
    >>> X_train.shape[1], len(X_test)
    (81, 786)
    """
    if name not in BENCHMARKS:
        raise ValueError(f"Unknown benchmark {name!r}; choose one of {sorted(BENCHMARKS)}.")
    benchmark = BENCHMARKS[name]
    bunch = _load(benchmark, data_dir)
    X = bunch.data.to_numpy(dtype=np.float64)
    y = np.asarray(bunch.target, dtype=np.float64)
    task, sequence, subject = (np.asarray(bunch.task), np.asarray(bunch.sequence),
                               np.asarray(bunch.subject))
    if not benchmark.per_subject:
        return {name: task_stream(X, y, task, sequence, order=benchmark.tasks,
                                  test_size=test_size)}
    streams = {}
    for who in ordered_unique(subject.tolist()):
        rows = subject == who
        streams[f"{name}/{who}"] = task_stream(X[rows], y[rows], task[rows], sequence[rows],
                                               order=benchmark.tasks, test_size=test_size)
    return streams
