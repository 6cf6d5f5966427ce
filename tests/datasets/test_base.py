"""The container every loader returns, and the runnable docstring examples."""


import numpy as np
import pandas as pd

from skprospective.datasets import make_gait_tasks, residual_limb
from skprospective.preprocessing import segment_starts

KEYS = {"data", "target", "task", "sequence", "subject", "time", "feature_names",
        "target_names", "task_names", "sampling_rate", "DESCR"}


def check_bunch(bunch):
    assert KEYS <= set(bunch)
    n = len(bunch.data)
    assert isinstance(bunch.data, pd.DataFrame) and list(bunch.data.columns) == bunch.feature_names
    assert isinstance(bunch.target, (pd.Series, pd.DataFrame)) and len(bunch.target) == n
    names = [bunch.target.name] if isinstance(bunch.target, pd.Series) else list(bunch.target)
    assert names == bunch.target_names
    assert not set(bunch.feature_names) & set(bunch.target_names)
    for key in ("task", "sequence", "subject", "time"):
        assert isinstance(bunch[key], np.ndarray) and bunch[key].shape == (n,), key
    assert bunch.task_names == list(dict.fromkeys(bunch.task))
    assert bunch.data.dtypes.eq(np.float64).all()
    assert np.isfinite(bunch.data.to_numpy()).all() and np.isfinite(bunch.target.to_numpy()).all()
    assert isinstance(bunch.sampling_rate, float) and bunch.sampling_rate > 0
    assert isinstance(bunch.DESCR, str) and "licen" in bunch.DESCR.lower()
    # One id per trial: a sequence id never comes back after another one, so windows built
    # from segment_starts never cross a trial; each trial has one task and one subject.
    runs = np.flatnonzero(segment_starts(n, bunch.sequence) == np.arange(n))
    assert len(runs) == len(set(bunch.sequence))
    frame = pd.DataFrame({"s": bunch.sequence, "t": bunch.task, "u": bunch.subject})
    assert frame.groupby("s")[["t", "u"]].nunique().eq(1).all().all()


def test_opencap_bunch(opencap):
    check_bunch(opencap)


def test_epic_bunch(epic):
    check_bunch(epic)


def test_cmu_bunch(cmu):
    check_bunch(cmu)


def test_synthetic_and_residual_bunches(opencap):
    check_bunch(make_gait_tasks(n_tasks=2, n_samples=100, random_state=0))
    check_bunch(residual_limb(opencap, level="transfemoral", resample_to=50))
