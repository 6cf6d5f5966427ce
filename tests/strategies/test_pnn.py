"""PNN: frozen old columns stay bit-identical, laterals are used, models save and load."""

import os
import pickle
import tempfile

import numpy as np
import pytest
import torch

from skprospective import load_model, save_model
from skprospective.strategies import PNN, FineTuning
from tests.helpers import incremental, learn, task_parts


def _snapshot(module):
    return {n: p.detach().clone() for n, p in module.named_parameters()}


@pytest.mark.parametrize("optimizer", ["adam", "sgd"])
def test_old_columns_and_heads_are_bit_identical_after_a_new_task(gait, optimizer):
    # weight decay would shrink any parameter the optimiser touches, gradient or not
    est = incremental(strategy=PNN(), optimizer=optimizer, weight_decay=1e-2)
    X0, _, s0 = next(iter(task_parts(gait).values()))
    learn(est, gait, n_tasks=1)
    first_predictions = est.predict(X0, task=est.tasks_[0], sequence=s0)
    for n in (2, 3):
        columns = [_snapshot(c) for c in est.module_.backbone.columns]
        heads = [_snapshot(h) for h in est.module_.heads]
        # The next column is made when its task is registered; make it now to see it learn.
        est.module_.backbone.ensure_columns(n)
        fresh = _snapshot(est.module_.backbone.columns[n - 1])
        learn(est, gait, n_tasks=n, start=n - 1)
        for i in range(n - 1):
            for name, p in est.module_.backbone.columns[i].named_parameters():
                assert torch.equal(p, columns[i][name]), (i, name)
            for name, p in est.module_.heads[i].named_parameters():
                assert torch.equal(p, heads[i][name]), (i, name)
        new = est.module_.backbone.columns[n - 1]
        assert all(not torch.equal(p, fresh[name]) for name, p in new.named_parameters())
        np.testing.assert_array_equal(est.predict(X0, task=est.tasks_[0], sequence=s0),
                                      first_predictions)


def test_a_one_task_pnn_is_the_plain_backbone(gait):
    pnn = learn(incremental(strategy=PNN()), gait, n_tasks=1)
    plain = learn(incremental(strategy=FineTuning()), gait, n_tasks=1)
    X, _, s = task_parts(gait)[pnn.tasks_[0]]
    np.testing.assert_allclose(pnn.predict(X, sequence=s), plain.predict(X, sequence=s),
                               rtol=1e-5, atol=1e-6)


def test_new_columns_read_the_old_ones_through_laterals(gait):
    est = learn(incremental(strategy=PNN()), gait)
    backbone = est.module_.backbone
    assert [len(c.feature_laterals) for c in backbone.columns] == [0, 1, 2]
    assert [len(c.block_laterals) for c in backbone.columns] == [0, 2, 2]  # 3-block TCN
    assert [len(b) for b in backbone.columns[2].block_laterals] == [2, 2]
    X, _, s = task_parts(gait)[est.tasks_[2]]
    before = est.predict(X, task=est.tasks_[2], sequence=s)
    with torch.no_grad():
        for p in backbone.columns[0].parameters():
            p.mul_(0.5)
    # Changing column 0 changes task 2's predictions: the laterals carry its features.
    assert not np.allclose(est.predict(X, task=est.tasks_[2], sequence=s), before)


@pytest.mark.parametrize("backbone", ["lstm", "mlp", "transformer", "linear"])
def test_other_backbones_get_feature_level_laterals(gait, backbone):
    est = learn(incremental(strategy=PNN(), backbone=backbone), gait, n_tasks=2)
    assert est.module_.backbone.lateral_mode == "features"
    assert len(est.module_.backbone.columns) == 2
    with pytest.raises(ValueError, match="TCN"):
        incremental(strategy=PNN(lateral="blocks"), backbone=backbone).partial_fit(
            *task_parts(gait)[est.tasks_[0]][:2])


def test_save_load_and_pickle_restore_every_column_and_keep_learning_alike(gait):
    est = learn(incremental(strategy=PNN()), gait, n_tasks=2)
    path = os.path.join(tempfile.mkdtemp(), "pnn.pt")
    save_model(est, path)
    loaded = load_model(path)
    unpickled = pickle.loads(pickle.dumps(est))
    X, _, s = task_parts(gait)[est.tasks_[1]]
    for other in (loaded, unpickled):
        assert len(other.module_.backbone.columns) == 2
        np.testing.assert_array_equal(other.predict(X, task=est.tasks_[1], sequence=s),
                                      est.predict(X, task=est.tasks_[1], sequence=s))
    learn(est, gait, start=2)
    learn(loaded, gait, start=2)
    X, _, s = task_parts(gait)[est.tasks_[2]]
    np.testing.assert_allclose(loaded.predict(X, task=est.tasks_[2], sequence=s),
                               est.predict(X, task=est.tasks_[2], sequence=s), rtol=1e-6)


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_transform_and_traced_inference_module_use_the_task_column(gait):
    est = learn(incremental(strategy=PNN()), gait)
    X, _, s = task_parts(gait)[est.tasks_[1]]
    features = est.transform(X, task=est.tasks_[1], sequence=s)
    assert features.shape == (len(X), est.module_.backbone.out_features)
    module = est.inference_module(task=est.tasks_[1])
    windows = torch.as_tensor(X[:40], dtype=torch.float32).unfold(0, est.window, 1)
    windows = windows.transpose(1, 2).contiguous()
    traced = torch.jit.trace(module, windows)
    torch.testing.assert_close(traced(windows), module(windows))
    expected = est.predict(X[:40], task=est.tasks_[1])[est.window - 1 :]
    np.testing.assert_allclose(module(windows).detach().numpy().ravel(), expected,
                               rtol=1e-4, atol=1e-4)


def test_a_shared_head_warns_that_old_tasks_can_forget_through_it(gait):
    est = learn(incremental(strategy=PNN(), head="shared"), gait, n_tasks=1)
    heads = [_snapshot(h) for h in est.module_.heads]
    with pytest.warns(UserWarning, match="shared head keeps training"):
        learn(est, gait, n_tasks=2, start=1)
    # the warning is true: the one head serving the first task has moved
    assert any(not torch.equal(p, heads[0][n]) for n, p in est.module_.heads[0].named_parameters())
