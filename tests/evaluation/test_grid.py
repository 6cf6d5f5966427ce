"""Experiment grids and searches on local processes and on a real Dask LocalCluster."""

import joblib
import numpy as np
import pandas as pd
import pytest
import sklearn
from sklearn.ensemble import RandomForestRegressor
from sklearn.model_selection import GridSearchCV, cross_validate
from sklearn.pipeline import make_pipeline
from skorch.callbacks import Callback

from skprospective import TaskIncrementalRegressor
from skprospective.evaluation import run_grid, split_task, task_holdout_split
from skprospective.evaluation._grid import COLUMNS
from skprospective.metrics import r2_scorer
from skprospective.preprocessing import CausalWindows
from skprospective.strategies import EWC, Replay
from tests.helpers import incremental, make_gait, task_parts


@pytest.fixture(scope="module")
def stream():
    return task_parts(make_gait())


@pytest.fixture(scope="module")
def estimators():
    return {
        "none": incremental(strategy="none"),
        "replay": incremental(strategy=Replay()),
        "forest": make_pipeline(CausalWindows(window=4),
                                RandomForestRegressor(n_estimators=5, random_state=123)),
    }


@pytest.fixture(scope="module")
def serial(estimators, stream):
    return run_grid(estimators, {"gait": stream}, seeds=[0, 1], progress=False)


@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip("distributed")
    # A real scheduler and two worker processes with one thread each, started here.
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


def _values(frame):
    return frame.drop(columns=["fit_seconds"]).reset_index(drop=True)


def test_tidy_frame_covers_every_cell(serial, stream):
    assert list(serial.columns) == list(COLUMNS)
    assert (serial["status"] == "ok").all() and serial["error"].isna().all()
    n_tasks = len(stream)
    per_cell = n_tasks * n_tasks * 3  # stages x tasks x metrics
    assert len(serial) == 3 * 2 * per_cell
    cells = serial.groupby(["estimator", "stream", "seed"]).size()
    assert cells.tolist() == [per_cell] * 6
    assert set(serial.attrs["cell_seconds"]) == set(cells.index)


def test_seed_reaches_nested_random_states(serial):
    final = serial.query("metric == 'r2' and stage == 2")
    by_seed = final.pivot_table(index=["estimator", "task"], columns="seed", values="value")
    # Different seeds give different models, for the deep estimators and for the forest
    # inside its pipeline (whose own random_state=123 is overridden by the cell's seed).
    for name in ("none", "replay", "forest"):
        assert not np.allclose(by_seed.loc[name, 0], by_seed.loc[name, 1]), name


def test_parallel_processes_give_the_serial_results(estimators, stream, serial):
    parallel = run_grid(estimators, {"gait": stream}, seeds=[0, 1], n_jobs=2, progress=False)
    pd.testing.assert_frame_equal(_values(parallel), _values(serial))


def test_a_failing_cell_is_reported_and_the_grid_goes_on(stream):
    broken = incremental(window=10_000)  # longer than every task: a clear ValueError
    frame = run_grid({"ok": incremental(), "broken": broken}, {"gait": stream}, seeds=[0],
                     progress=False)
    failed = frame[frame["estimator"] == "broken"]
    assert len(failed) == 1 and failed["status"].item() == "failed"
    assert failed["error"].item().startswith("ValueError: Task")
    assert "too few for a time-ordered split" in failed["error"].item()
    assert "Traceback" in frame.attrs["tracebacks"][("broken", "gait", 0)]
    assert (frame.loc[frame["estimator"] == "ok", "status"] == "ok").all()


def test_bad_grids_are_refused(stream):
    with pytest.raises(ValueError, match="at least one estimator"):
        run_grid({}, {"gait": stream})
    with pytest.raises(ValueError, match="seeds is empty"):
        run_grid({"a": incremental()}, {"gait": stream}, seeds=[])


def test_grid_on_a_dask_cluster_equals_the_serial_run(dask_client, estimators, stream, serial):
    with joblib.parallel_backend("dask"):
        on_cluster = run_grid(estimators, {"gait": stream}, seeds=[0, 1], progress=False)
    pd.testing.assert_frame_equal(_values(on_cluster), _values(serial))
    # The cells really ran on the two worker processes.
    assert len(dask_client.scheduler_info()["workers"]) == 2


def _search_data():
    X, y, task, sequence = make_gait()
    return X, y, task


def test_grid_search_with_processes_and_on_dask(dask_client):
    X, y, task = _search_data()
    base = incremental(strategy=EWC(), fit_mode="sequential")
    grid = {"strategy__ewc_lambda": [1.0, 1000.0]}
    with sklearn.config_context(enable_metadata_routing=True):
        base.set_fit_request(task=True)
        cv = task_holdout_split(task)
        serial = GridSearchCV(base, grid, cv=cv, scoring=r2_scorer).fit(X, y, task=task)
        local = GridSearchCV(base, grid, cv=cv, scoring=r2_scorer, n_jobs=2).fit(X, y, task=task)
        with joblib.parallel_backend("dask"):
            remote = GridSearchCV(base, grid, cv=cv, scoring=r2_scorer).fit(X, y, task=task)
    expected = serial.cv_results_["mean_test_score"]
    assert not np.isclose(expected[0], expected[1])  # the penalty matters
    np.testing.assert_array_equal(local.cv_results_["mean_test_score"], expected)
    np.testing.assert_array_equal(remote.cv_results_["mean_test_score"], expected)


def test_cross_validate_on_dask(dask_client):
    X, y, task = _search_data()
    est = incremental(strategy=Replay(), fit_mode="sequential")
    with sklearn.config_context(enable_metadata_routing=True):
        est.set_fit_request(task=True)
        cv = task_holdout_split(task)
        serial = cross_validate(est, X, y, cv=cv, scoring=r2_scorer, params={"task": task})
        with joblib.parallel_backend("dask"):
            remote = cross_validate(est, X, y, cv=cv, scoring=r2_scorer, params={"task": task})
    np.testing.assert_array_equal(remote["test_score"], serial["test_score"])


def test_estimators_ship_to_workers_with_their_thread_policy(dask_client):
    X, y, task = _search_data()
    est = TaskIncrementalRegressor(**TaskIncrementalRegressor._get_test_params())

    def threads_during_fit(estimator):
        import torch

        seen = []
        estimator.set_params(callbacks=[_Threads(seen)]).fit(X[task == task[0]],
                                                              y[task == task[0]])
        return seen[0], torch.get_num_threads()

    during, after = dask_client.submit(threads_during_fit, est).result()
    assert during == 1  # "auto": one thread per training, also on a worker
    assert after >= 1


class _Threads(Callback):
    """A skorch callback that records torch's thread count when a training starts."""

    def __init__(self, seen):
        self.seen = seen

    def on_train_begin(self, net, **kwargs):
        import torch

        self.seen.append(torch.get_num_threads())


def _analysis(result, stream):
    label = list(stream)[-1]
    X_te, y_te, seq_te = stream[label][2], stream[label][3], stream[label][5]
    score = result.estimator.score(X_te, y_te, task=label, sequence=seq_te)
    return {"last_task": pd.DataFrame({"task": [label], "score": [score]})}


def test_analyses_run_on_the_fitted_model_in_the_worker(stream):
    split = {label: split_task(*parts) for label, parts in stream.items()}
    frame = run_grid({"a": incremental(), "b": incremental(strategy="none")},
                     {"gait": split}, seeds=[0, 1], n_jobs=2, analyse=_analysis,
                     progress=False)
    table = frame.attrs["analyses"]["last_task"]
    assert list(table.columns) == ["estimator", "stream", "seed", "task", "score"]
    assert table[["estimator", "seed"]].values.tolist() == [["a", 0], ["a", 1], ["b", 0],
                                                             ["b", 1]]
    # The score the analysis saw is the one the protocol recorded for the last stage.
    final = frame.query("metric == 'r2' and stage == 2 and task == @table.task[0]")
    np.testing.assert_allclose(table["score"], final["value"])
