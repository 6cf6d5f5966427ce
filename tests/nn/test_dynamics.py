"""DynamicsModel: g(x_{k-h+1..k}, y_k) -> x_{k+1} sees its whole history."""

import torch

from skprospective.nn import DynamicsModel


def test_model_uses_its_history():
    torch.manual_seed(0)
    g = DynamicsModel(2, 1, history=3)
    x = torch.randn(4, 3, 2)
    y = torch.zeros(4, 1)
    changed = x.clone()
    changed[:, 0] += 1.0  # the oldest sample of the history
    assert not torch.allclose(g(x, y), g(changed, y))
    assert g.net[0].in_features == 3 * 2 + 1


def test_history_one_takes_single_samples():
    torch.manual_seed(0)
    g = DynamicsModel(2, 1)
    assert g.net[0].in_features == 2 + 1
    x, y = torch.randn(5, 2), torch.randn(5, 1)
    out = g(x, y)
    assert out.shape == (5, 2)
    assert not torch.allclose(g(x, y + 1.0), out)  # the command is an input
