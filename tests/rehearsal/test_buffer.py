"""TaskBalancedReservoir: balanced, bounded, uniform, aligned extras, and its state_dict."""

import numpy as np
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from skprospective.rehearsal import EXTRA_FIELDS, TaskBalancedReservoir, rehearsal_paths


def _offer(buf, task, n, value):
    buf.add(task, np.full((n, 3, 2), value, dtype=np.float32), np.full((n, 1), value))


@settings(max_examples=50, deadline=None)
@given(
    capacity=st.integers(0, 300),
    sizes=st.lists(st.integers(1, 200), min_size=1, max_size=6),
)
def test_reservoir_is_balanced_and_bounded(capacity, sizes):
    buf = TaskBalancedReservoir(capacity, np.random.default_rng(0))
    for t, n in enumerate(sizes):
        _offer(buf, t, n, t)
        buf.rebalance(buf.quota())
        kept = {task: len(items) for task, items in buf.items.items()}
        assert sum(kept.values()) <= capacity
        quota = capacity // (t + 1)
        for task, count in kept.items():
            assert count == min(quota, sizes[task])


def test_reservoir_keeps_a_uniform_subset_of_each_task():
    buf = TaskBalancedReservoir(2000, np.random.default_rng(1))
    windows = np.arange(10000, dtype=np.float32).reshape(-1, 1, 1).repeat(3, axis=1)
    buf.add("walk", windows, np.zeros((10000, 1)))
    buf.add("ramp", windows, np.zeros((10000, 1)))
    buf.rebalance(buf.quota())
    kept = buf.items["walk"].windows[:, 0, 0]
    assert len(kept) == 1000
    # Uniform over the stream: each tenth of the recording holds about a tenth of the kept steps.
    counts = np.histogram(kept, bins=10, range=(0, 10000))[0]
    assert counts.min() > 60 and counts.max() < 140


def test_shrinking_keeps_the_previously_kept_steps():
    buf = TaskBalancedReservoir(100, np.random.default_rng(2))
    buf.add("walk", np.arange(500, dtype=np.float32).reshape(-1, 1, 1), np.zeros((500, 1)))
    buf.rebalance(buf.quota())
    before = set(buf.items["walk"].windows[:, 0, 0])
    buf.add("ramp", np.zeros((500, 1, 1), dtype=np.float32), np.zeros((500, 1)))
    buf.rebalance(buf.quota())
    after = set(buf.items["walk"].windows[:, 0, 0])
    assert len(after) == 50 and after <= before


def test_reservoir_keeps_the_extras_aligned_with_their_windows():
    buf = TaskBalancedReservoir(40, np.random.default_rng(3))
    xs = np.arange(100, dtype=np.float32)[:, None]
    ys = 10 * xs
    for start, stop in ((0, 50), (50, 100)):  # the same task offered twice
        part = slice(start, stop)
        extras = rehearsal_paths(xs[part], ys[part], np.zeros(stop - start), 0, horizon=3)
        windows = np.repeat(xs[part][:, None], 2, axis=1)
        buf.add("walk", windows, ys[part], **extras)
    buf.rebalance(buf.quota())
    items = buf.items["walk"]
    assert len(items) == 40 and items.horizon == 3
    k = items.windows[:, -1, 0]
    last = np.where(k < 50, 49, 99)
    np.testing.assert_array_equal(items.future[:, :, 0], np.minimum(k[:, None] + [1, 2], last[:, None]))
    np.testing.assert_array_equal(items.paths[:, 1, 0], items.targets[:, 0])
    np.testing.assert_array_equal(items.n_future, np.minimum(last - k, 2))
    head = items.head(5)
    np.testing.assert_array_equal(head.future, items.future[:5])
    # Without extras (a restored buffer) the fields are dropped, not mixed.
    buf.add("walk", np.zeros((3, 2, 1), np.float32), np.zeros((3, 1)))
    assert buf.items["walk"].future is None and buf.items["walk"].horizon == 1


def _filled(capacity, sizes, horizon, seed):
    """A reservoir offered ``sizes`` steps per task (the last task twice), with extras."""
    buf = TaskBalancedReservoir(capacity, np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 1)
    offers = [(t, n) for t, n in enumerate(sizes)] + [(len(sizes) - 1, sizes[-1])]
    for task, n in offers:
        xs = rng.normal(size=(n, 2)).astype(np.float32)
        ys = rng.normal(size=(n, 1)).astype(np.float32)
        extras = rehearsal_paths(xs, ys, np.zeros(n), 0, horizon=horizon)
        windows = np.repeat(xs[:, None], 3, axis=1)
        buf.add(f"task{task}", windows, ys, **extras)
        buf.rebalance(buf.quota())
    return buf


def _assert_same_items(a, b):
    assert list(a.items) == list(b.items)
    assert a.offered == b.offered and a.capacity == b.capacity
    for label in a.items:
        x, y = a.items[label], b.items[label]
        for field in ("windows", "targets", "keys", *EXTRA_FIELDS):
            left, right = getattr(x, field), getattr(y, field)
            assert (left is None) == (right is None), field
            if left is not None:
                assert left.dtype == right.dtype, field
                np.testing.assert_array_equal(left, right, err_msg=field)


@settings(max_examples=30, deadline=None)
@given(capacity=st.integers(0, 120), sizes=st.lists(st.integers(1, 40), min_size=1, max_size=4),
       horizon=st.integers(1, 4), seed=st.integers(0, 2**16))
def test_state_dict_round_trip_restores_every_item(capacity, sizes, horizon, seed):
    buf = _filled(capacity, sizes, horizon, seed)
    copy = TaskBalancedReservoir(0, np.random.default_rng(99)).load_state_dict(buf.state_dict())
    _assert_same_items(buf, copy)
    assert copy.quota() == buf.quota()
    assert all(copy.quota(t) == buf.quota(t) for t in buf.items)
    for label in buf.items:
        assert copy.items[label].horizon == buf.items[label].horizon


def test_state_dict_is_plain_tensors_that_torch_loads_safely(tmp_path):
    buf = _filled(60, [30, 20], horizon=3, seed=0)
    torch.save(buf.state_dict(), tmp_path / "buffer.pt")
    state = torch.load(tmp_path / "buffer.pt", weights_only=True)
    _assert_same_items(buf, TaskBalancedReservoir(0, np.random.default_rng(0)).load_state_dict(state))


def test_a_restored_reservoir_shrinks_to_the_same_steps():
    # The priorities are part of the state: a restored buffer drops the same steps.
    buf = _filled(90, [40, 40, 40], horizon=1, seed=3)
    copy = TaskBalancedReservoir(0, np.random.default_rng(7)).load_state_dict(buf.state_dict())
    for reservoir in (buf, copy):
        reservoir.rebalance(5)
    _assert_same_items(buf, copy)
