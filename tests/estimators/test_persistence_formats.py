"""Model-file format versions: files of format 1 still load; format 2 stores rehearsal
windows compactly (distinct sample rows plus indices) and restores them bit for bit.

``data/model_v1.skp`` was written by ``save_model`` of format 1 (every rehearsal window
stored whole), by the code of commit 68b4e16 (before the compact format and before the
current defaults), with ``tests/helpers.py`` of that commit::

    bunch = make_gait_tasks(n_tasks=3, n_samples=240, random_state=0)
    X = bunch.data.iloc[:, :4]; y = bunch.target (ravelled); task, seq = bunch.task, bunch.sequence
    est = prospective(horizon=2, rehearsal_size=120, backbone_params={"channels": 8},
                      head_hidden=8, dynamics_hidden=8)        # tests.helpers
    for label in the tasks in order: est.partial_fit(X[rows], y[rows], task=label, sequence=...)
    save_model(est, "model_v1.skp")
    np.save("model_v1_predictions.npy", [est.predict(X[:200], task=t) for t in est.tasks_])
"""

from pathlib import Path

import numpy as np
import pytest
import torch

from skprospective import ProspectiveRehearsalRegressor, load_model, save_model
from skprospective.datasets import make_gait_tasks
from skprospective.rehearsal import TaskBalancedReservoir
from tests.helpers import assert_same_state, learn, prospective

DATA = Path(__file__).with_name("data")
FIELDS = ("windows", "targets", "keys", "future", "paths", "n_future", "positions")


@pytest.fixture(scope="module")
def fixture_inputs():
    bunch = make_gait_tasks(n_tasks=3, n_samples=240, random_state=0)
    X = bunch.data.iloc[:, :4]
    y = np.asarray(bunch.target, dtype=float).ravel()
    return X, y, np.asarray(bunch.task), np.asarray(bunch.sequence)


def assert_same_buffer(a, b):
    assert list(a.items) == list(b.items) and a.offered == b.offered
    for label in a.items:
        for field in FIELDS:
            left, right = getattr(a.items[label], field), getattr(b.items[label], field)
            assert left.dtype == right.dtype, field
            np.testing.assert_array_equal(left, right, err_msg=field)


def test_the_fixture_is_a_format_1_file():
    archive = torch.load(DATA / "model_v1.skp", weights_only=True)
    assert archive["version"] == 1
    assert "layout" not in archive["state"]["buffer"]  # windows stored whole


def test_a_format_1_file_loads_and_predicts_as_saved(fixture_inputs):
    X, *_ = fixture_inputs
    est = load_model(DATA / "model_v1.skp")
    assert type(est) is ProspectiveRehearsalRegressor and est.horizon == 2
    expected = np.load(DATA / "model_v1_predictions.npy")
    for k, label in enumerate(est.tasks_):
        np.testing.assert_allclose(est.predict(X[:200], task=label), expected[k],
                                   rtol=1e-6, atol=1e-6)
    items = est.buffer_.items[est.tasks_[0]]
    assert items.windows.shape[1:] == (est.window + 1, 4) and items.horizon == 2


def test_a_format_1_file_resaved_as_format_2_restores_the_same_state(tmp_path, fixture_inputs):
    old = load_model(DATA / "model_v1.skp")
    save_model(old, tmp_path / "v2.skp")
    assert torch.load(tmp_path / "v2.skp", weights_only=True)["version"] == 2
    new = load_model(tmp_path / "v2.skp")
    assert_same_buffer(old.buffer_, new.buffer_)
    for label in old.rehearsal_samples_:
        for a, b in zip(old.rehearsal_samples_[label], new.rehearsal_samples_[label]):
            assert a.dtype == b.dtype and torch.equal(a, b)
    assert_same_state(old.module_.state_dict(), new.module_.state_dict())
    # Both keep learning the same way.
    X, y, task, sequence = fixture_inputs
    rows = task == old.tasks_[0]
    for est in (old, new):
        est.partial_fit(X[rows], y[rows], task="again", sequence=sequence[rows])
    np.testing.assert_array_equal(old.predict(X[:50], task="again"),
                                  new.predict(X[:50], task="again"))


def test_format_2_is_compact(gait, tmp_path):
    """The kept windows overlap: stored as rows plus indices the file shrinks several-fold."""
    est = learn(prospective(window=16, backbone_params={"channels": 8}, head_hidden=8,
                            dynamics_hidden=8), gait)
    save_model(est, tmp_path / "model.skp")
    whole = sum(i.windows.nbytes + i.future.nbytes for i in est.buffer_.items.values()) + sum(
        w.numel() * w.element_size() for w, _ in est.rehearsal_samples_.values())
    state = torch.load(tmp_path / "model.skp", weights_only=True)["state"]
    stored = _nbytes(state["buffer"]) + _nbytes(state["rehearsal"])
    assert stored < whole / 3  # here 6 features; 81 (the OpenCap model) gives ~1/14
    state = est.buffer_.state_dict()
    assert state["layout"] == 2
    for item, kept in zip(state["items"], est.buffer_.items.values()):
        assert item["windows"].dtype == torch.int32
        assert item["samples"].shape[0] < kept.windows.shape[0] * kept.windows.shape[1] / 4
    copy = TaskBalancedReservoir(0, np.random.default_rng(0)).load_state_dict(state)
    assert_same_buffer(est.buffer_, copy)


def _nbytes(state):
    if isinstance(state, torch.Tensor):
        return state.numel() * state.element_size()
    if isinstance(state, dict):
        return sum(_nbytes(v) for v in state.values())
    if isinstance(state, (list, tuple)):
        return sum(_nbytes(v) for v in state)
    return 0


def test_a_newer_reservoir_layout_is_refused():
    buf = TaskBalancedReservoir(10, np.random.default_rng(0))
    buf.add("walk", np.zeros((5, 3, 2)), np.zeros((5, 1)))
    state = {**buf.state_dict(), "layout": 99}
    with pytest.raises(ValueError, match="layout 99 is newer"):
        TaskBalancedReservoir(0, np.random.default_rng(0)).load_state_dict(state)


def test_exact_rows_survive_signed_zeros_and_repeats():
    windows = np.array([[[0.0, 1.0], [-0.0, 1.0]], [[-0.0, 1.0], [0.0, 1.0]]], np.float32)
    buf = TaskBalancedReservoir(10, np.random.default_rng(0))
    buf.add("walk", windows, np.zeros((2, 1), np.float32))
    copy = TaskBalancedReservoir(0, np.random.default_rng(0)).load_state_dict(buf.state_dict())
    restored = copy.items["walk"].windows
    np.testing.assert_array_equal(np.signbit(restored), np.signbit(buf.items["walk"].windows))
    assert buf.state_dict()["items"][0]["samples"].shape == (2, 2)
