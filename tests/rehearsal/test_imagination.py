"""Imagination: the paper's one-step imagined window, longer rollouts, and matched noise."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from skprospective.nn import DynamicsModel, MultiTaskNet, TCNBackbone
from skprospective.rehearsal import imagine_next_samples, imagine_rollout, matched_noise


def test_imagined_window_replaces_only_the_last_sample():
    torch.manual_seed(0)
    net = MultiTaskNet(TCNBackbone(2, 4), n_outputs=1)
    net.add_task()
    g = DynamicsModel(2, 1)
    windows = torch.randn(6, 5, 2)
    imagined = imagine_next_samples(net.eval(), g.eval(), windows, 0)
    assert imagined.shape == (6, 4, 2)
    torch.testing.assert_close(imagined[:, :-1], windows[:, 1:-1])
    with torch.no_grad():
        expected = g(windows[:, -2], net(windows[:, :-1], torch.zeros(6, dtype=torch.long)))
    torch.testing.assert_close(imagined[:, -1], expected)
    assert not torch.allclose(imagined[:, -1], windows[:, -1])


def test_rollout_of_one_step_is_the_papers_imagination_and_longer_ones_chain():
    torch.manual_seed(0)
    net = MultiTaskNet(TCNBackbone(2, 4), n_outputs=1).eval()
    net.add_task()
    g = DynamicsModel(2, 1).eval()
    windows, future = torch.randn(6, 5, 2), torch.randn(6, 2, 2)
    paths = torch.randn(6, 4, 1)

    def step(x, command, x_next, deviations, position):
        return g(x, command)
    one, targets, steps = imagine_rollout(net, step, windows, 0, paths=paths[:, :2], n_steps=1)
    torch.testing.assert_close(one, imagine_next_samples(net, g, windows, 0), rtol=0, atol=0)
    torch.testing.assert_close(targets, paths[:, 1])
    three, targets, steps = imagine_rollout(net, step, windows, 0, future=future, paths=paths,
                                            n_steps=[3, 3, 2, 1, 3, 3])
    with torch.no_grad():
        current = windows[:, :-1]
        for _ in range(3):
            x_hat = g(current[:, -1], net(current, torch.zeros(6, dtype=torch.long)))
            current = torch.cat([current[:, 1:], x_hat[:, None]], dim=1)
    torch.testing.assert_close(three[[0, 1, 4, 5]], current[[0, 1, 4, 5]])
    torch.testing.assert_close(targets[:, 0], paths[np.arange(6), [3, 3, 2, 1, 3, 3], 0])
    with pytest.raises(ValueError, match="n_steps"):
        imagine_rollout(net, step, windows, 0, n_steps=2)


@settings(max_examples=40, deadline=None)
@given(steps=st.lists(st.integers(1, 4), min_size=2, max_size=30), seed=st.integers(0, 2**16))
def test_matched_noise_touches_only_the_imagined_rows(steps, seed):
    rng = np.random.default_rng(seed)
    steps = np.asarray(steps)
    originals = torch.as_tensor(rng.normal(size=(len(steps), 5, 3)), dtype=torch.float32)
    imagined = originals + torch.as_tensor(rng.normal(size=originals.shape), dtype=torch.float32)
    noisy = matched_noise(originals, imagined, steps, np.random.default_rng(seed))
    assert noisy.shape == originals.shape and noisy.dtype == originals.dtype
    recorded = torch.as_tensor(np.arange(5)[None, :] < 5 - steps[:, None])
    assert torch.equal(noisy[recorded], originals[recorded])
    assert not torch.equal(noisy[~recorded], originals[~recorded])


def test_matched_noise_has_the_size_of_the_imagination_at_each_depth():
    rng = np.random.default_rng(0)
    n = 4000
    originals = torch.zeros(n, 4, 2)
    imagined = originals.clone()
    imagined[:, -1] = torch.as_tensor(rng.normal(scale=[2.0, 0.5], size=(n, 2)), dtype=torch.float32)
    imagined[:, -2] = torch.as_tensor(rng.normal(scale=[0.1, 3.0], size=(n, 2)), dtype=torch.float32)
    noisy = matched_noise(originals, imagined, np.full(n, 2), np.random.default_rng(1))
    np.testing.assert_allclose(noisy[:, -1].std(0), [2.0, 0.5], rtol=0.05)
    np.testing.assert_allclose(noisy[:, -2].std(0), [0.1, 3.0], rtol=0.05)


def test_a_step_can_stop_items_and_their_windows_and_targets_stay_consistent():
    torch.manual_seed(0)
    net = MultiTaskNet(TCNBackbone(2, 4, channels=4), n_outputs=1)
    net.add_task()
    m, horizon = 6, 4
    windows = torch.randn(m, 5, 2)
    future = torch.randn(m, horizon - 1, 2)
    paths = torch.randn(m, horizon + 1, 1)
    # Item i is refused at step i (items 4 and 5 never): it keeps the window of i steps.
    def step(x, command, x_next, deviations, position, calls=[0]):  # noqa: B006
        j = calls[0]
        calls[0] += 1
        keep = torch.as_tensor(np.arange(m) != j)
        return x + 1.0, keep

    out, targets, n_steps = imagine_rollout(net, step, windows, 0, future=future, paths=paths)
    assert n_steps.tolist() == [0, 1, 2, 3, 4, 4]
    np.testing.assert_array_equal(out[0], windows[0, :-1])  # stopped before any step
    np.testing.assert_array_equal(targets[:, 0], paths[np.arange(m), n_steps, 0])
    # An item that stopped after j steps holds j imagined samples at the end of its window.
    for i, j in enumerate(n_steps):
        recorded = windows[i, :-1]
        assert torch.equal(out[i, : out.shape[1] - j], recorded[j:])
