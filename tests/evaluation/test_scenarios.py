"""Task streams and the standard benchmark scenarios on the real datasets."""

import numpy as np
import pytest

from skprospective.evaluation import BENCHMARKS, benchmark_streams, task_stream


def test_task_stream_holds_out_each_tasks_end_in_time_order():
    X = np.arange(30.0)[:, None]
    task = np.repeat(["a", "b", "c"], 10)
    seq = np.repeat([0, 1, 2, 3, 4, 5], 5)
    stream = task_stream(X, X.ravel(), task, seq, order=["c", "a"], test_size=0.3)
    assert list(stream) == ["c", "a"]
    X_tr, y_tr, X_te, y_te, s_tr, s_te = stream["a"]
    assert y_tr.tolist() == list(range(7)) and y_te.tolist() == [7.0, 8.0, 9.0]
    assert s_te.tolist() == [1, 1, 1]
    with pytest.raises(ValueError, match="Unknown task"):
        task_stream(X, X.ravel(), task, order=["d"])
    with pytest.raises(ValueError, match="too few"):
        task_stream(X[:11], X[:11, 0], np.r_[["a"] * 10, ["b"]])


def test_bundled_scenario_is_the_main_jobs_stream():
    streams = benchmark_streams("opencap")
    stream = streams["opencap"]
    assert list(stream) == list(BENCHMARKS["opencap"].tasks)
    sizes = {k: (len(v[0]), len(v[2])) for k, v in stream.items()}
    assert sizes["squat"] == (1834, 786) and sizes["walking"] == (298, 128)
    assert all(v[0].shape[1] == 81 for v in stream.values())  # transfemoral residual body


@pytest.mark.parametrize("name, n_streams, n_features", [
    ("epic5", 1, 12), ("epic10", 1, 12), ("cmu", 1, 171), ("hamner", 7, 72)])
def test_shared_scenarios(shared_datasets, name, n_streams, n_features):
    streams = benchmark_streams(name, shared_datasets)
    assert len(streams) == n_streams
    for stream in streams.values():
        assert list(stream) == list(BENCHMARKS[name].tasks)
        for X_tr, _, X_te, *_ in stream.values():
            assert X_tr.shape[1] == n_features and np.isfinite(X_tr).all()
            assert 0.25 < len(X_te) / (len(X_tr) + len(X_te)) < 0.35


def test_missing_data_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="epic-oa08-treadmill-speeds"):
        benchmark_streams("epic5", tmp_path)
    with pytest.raises(ValueError, match="needs data_dir"):
        benchmark_streams("cmu")
    with pytest.raises(ValueError, match="Unknown benchmark"):
        benchmark_streams("stairs")
