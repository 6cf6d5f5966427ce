"""The main job: task-incremental learning on the bundled real gait data.

The heavy imports (data, estimators, evaluation) happen when the command runs, so that
``skprospective --version`` and every other sub-command do not pay for them.
"""

import time

import numpy as np

TASK_ORDER = ["walking", "walking_toe_in", "walking_toe_out", "walking_trunk_sway",
              "sit_to_stand", "squat", "drop_jump"]


def opencap_task_stream(target="knee_angle_r", level="transfemoral", test_fraction=0.3):
    """Bundled OpenCap activities as an ordered task stream for :func:`task_incremental`.

    Each task's trials are kept in recording order; the last ``test_fraction`` of
    its samples (in time order) is held out for testing.
    """
    from ..datasets import load_opencap_activities, residual_limb

    bunch = residual_limb(load_opencap_activities(target=target), target=target, level=level)
    X = bunch.data.to_numpy(dtype=float)
    y = np.asarray(bunch.target, dtype=float).ravel()
    task, sequence = np.asarray(bunch.task), np.asarray(bunch.sequence)
    stream = {}
    for label in [t for t in TASK_ORDER if t in set(task)]:
        rows = np.flatnonzero(task == label)
        cut = int(round(len(rows) * (1 - test_fraction)))
        tr, te = rows[:cut], rows[cut:]
        stream[label] = (X[tr], y[tr], X[te], y[te], sequence[tr], sequence[te])
    return stream, bunch


def make_estimators(max_epochs=30, random_state=0, window=32):
    from ..estimators import ProspectiveRehearsalRegressor, TaskIncrementalRegressor

    common = dict(window=window, max_epochs=max_epochs, random_state=random_state)
    return {
        "none": TaskIncrementalRegressor(strategy="none", **common),
        "replay": TaskIncrementalRegressor(strategy="replay", **common),
        "prospective": ProspectiveRehearsalRegressor(**common),
    }


def run(max_epochs=30, random_state=0, strategies=("none", "replay", "prospective"),
        window=32, print_fn=print):
    """Learn the OpenCap tasks in order with each strategy; return the final R² table."""
    import pandas as pd

    from ..evaluation import task_incremental

    stream, bunch = opencap_task_stream()
    sizes = {k: (len(v[0]), len(v[2])) for k, v in stream.items()}
    print_fn("Bundled real data: OpenCap/AddBiomechanics activities, 1 subject, 100 Hz")
    print_fn(f"Target knee_angle_r (transfemoral: {bunch.data.shape[1]} residual-body inputs); "
             f"tasks learned in order (train/test samples): {sizes}")
    estimators = make_estimators(max_epochs, random_state, window)
    table, timing = {}, {}
    for name in strategies:
        start = time.perf_counter()
        result = task_incremental(estimators[name], stream)
        timing[name] = time.perf_counter() - start
        table[name] = result.final["r2"]
        table[f"{name} FR"] = np.r_[result.forgetting, np.nan]
        print_fn(f"  {name}: {timing[name]:.0f} s")
    frame = pd.DataFrame(table)
    frame.loc["mean"] = frame.mean()
    print_fn("\nR² on each task's held-out data after learning all tasks in sequence "
             "(FR: forgetting ratio of RMSE, lower is better):")
    print_fn(frame.round(3).to_string())
    return frame


def register(subparsers):
    """Add the ``demo`` sub-command to an :mod:`argparse` ``subparsers`` object."""
    demo = subparsers.add_parser(
        "demo", help="learn the bundled real gait tasks in sequence: none vs replay vs prospective"
    )
    demo.add_argument("--max-epochs", type=int, default=30, help="epochs per task (default 30)")
    demo.add_argument("--window", type=int, default=32,
                      help="causal window in samples (default 32)")
    demo.add_argument("--random-state", type=int, default=0, help="seed (default 0)")
    demo.set_defaults(func=lambda args: run(max_epochs=args.max_epochs,
                                            random_state=args.random_state, window=args.window))
