"""Gaussian-noise rehearsal: prospective's sample count, noise where and as large as asked."""

import numpy as np
import pytest
import torch

from skprospective.rehearsal import RehearsalItems
from skprospective.strategies import GaussianNoiseRehearsal, Prospective, Replay
from tests.helpers import fast_strategy, incremental, learn


@pytest.mark.parametrize("size", [30, 90, 3000])
def test_noise_adds_exactly_as_many_samples_as_prospective(gait, size):
    counts = {}
    # The paper's same-size composition ("shared"); "extra" adds the same share on top.
    for strategy, obj in [("noise", GaussianNoiseRehearsal(budget="shared")),
                          ("prospective", fast_strategy(Prospective, budget="shared",
                                                        imagine_if="always")),
                          ("replay", Replay())]:
        est = incremental(strategy=obj, rehearsal_size=size)
        counts[strategy] = []
        for n in (1, 2, 3):
            learn(est, gait, n_tasks=n, start=n - 1)
            counts[strategy].append({k: len(w) for k, (w, _) in est.rehearsal_samples_.items()})
            assert sum(counts[strategy][-1].values()) <= size
            assert len(set(counts[strategy][-1].values())) == 1
    assert counts["noise"] == counts["prospective"] == counts["replay"]


@pytest.mark.parametrize("quota", [0, 1, 7, 40, 400])
@pytest.mark.parametrize("fraction", [0.0, 0.3, 0.5, 1.0])
def test_split_matches_prospective_for_any_quota(quota, fraction):
    rng = np.random.default_rng(0)
    items = RehearsalItems(rng.normal(size=(50, 5, 2)).astype(np.float32),
                           rng.normal(size=(50, 1)).astype(np.float32), np.arange(50.0))
    noise = GaussianNoiseRehearsal(noisy_fraction=fraction)
    prospective = Prospective(imagined_fraction=fraction)
    assert noise.rehearsal_steps(quota) == prospective.rehearsal_steps(quota)
    kept = items.head(noise.rehearsal_steps(quota))
    windows, targets = noise.rehearsal(None, 0, kept, quota, rng)
    expected = sum(min(n, len(kept)) for n in prospective._split(quota))
    assert len(windows) == len(targets) == expected


def _items(n=4000, seed=0):
    rng = np.random.default_rng(seed)
    scales = np.array([1.0, 3.0, 0.2], dtype=np.float32)
    windows = (rng.normal(size=(n, 6, 3)) * scales).astype(np.float32)
    return RehearsalItems(windows, rng.normal(size=(n, 1)).astype(np.float32),
                          rng.random(n)), scales


def test_noise_is_on_the_newest_sample_with_the_requested_std():
    items, scales = _items()
    strategy = GaussianNoiseRehearsal(scale=0.5)
    windows, targets = strategy.rehearsal(None, 0, items, 2 * len(items),
                                          np.random.default_rng(1))
    originals, noisy = windows[: len(items)], windows[len(items) :]
    torch.testing.assert_close(originals, torch.as_tensor(items.windows[:, 1:]))
    torch.testing.assert_close(noisy[:, :-1], originals[:, :-1])  # older samples untouched
    torch.testing.assert_close(targets[: len(items)], targets[len(items) :])
    noise_std = (noisy[:, -1] - originals[:, -1]).std(dim=0).numpy()
    np.testing.assert_allclose(noise_std, 0.5 * scales, rtol=0.05)


def test_window_mode_perturbs_every_sample():
    items, scales = _items()
    windows, _ = GaussianNoiseRehearsal(scale=0.5, where="window").rehearsal(
        None, 0, items, 2 * len(items), np.random.default_rng(1))
    diff = (windows[len(items) :] - windows[: len(items)]).numpy()
    np.testing.assert_allclose(diff.reshape(-1, 3).std(axis=0), 0.5 * scales, rtol=0.05)


def test_noise_is_fixed_by_random_state(gait):
    a = learn(incremental(strategy=GaussianNoiseRehearsal()), gait, n_tasks=1)
    b = learn(incremental(strategy=GaussianNoiseRehearsal()), gait, n_tasks=1)
    c = learn(incremental(strategy=GaussianNoiseRehearsal(), random_state=1), gait, n_tasks=1)
    label = a.tasks_[0]
    torch.testing.assert_close(a.rehearsal_samples_[label][0], b.rehearsal_samples_[label][0])
    assert not torch.equal(a.rehearsal_samples_[label][0], c.rehearsal_samples_[label][0])


def test_a_subclass_can_set_the_noise_level():
    class Fixed(GaussianNoiseRehearsal):
        def noise_std(self, module, task_index, items):
            return np.array([0.0, 1.0, 0.0])

    items, _ = _items()
    windows, _ = Fixed().rehearsal(None, 0, items, 2 * len(items), np.random.default_rng(1))
    diff = (windows[len(items) :, -1] - windows[: len(items), -1]).numpy()
    np.testing.assert_allclose(diff.std(axis=0), [0.0, 1.0, 0.0], atol=0.05)
