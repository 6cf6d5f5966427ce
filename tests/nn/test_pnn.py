"""ProgressiveColumns: frozen columns stay frozen, in eval mode too."""

from functools import partial

import torch

from skprospective.nn import ProgressiveColumns, TCNBackbone


def test_frozen_columns_stay_in_eval_mode():
    net = ProgressiveColumns(partial(TCNBackbone, 2, 8, channels=4, dropout=0.5))
    net.add_column()
    net.freeze_except(1)
    net.train()
    assert not net.columns[0].training and net.columns[1].training
    x = torch.randn(3, 8, 2)
    torch.manual_seed(0)
    a = net._features(x, 1)[0]
    torch.manual_seed(1)
    b = net._features(x, 1)[0]
    assert torch.equal(a, b)  # no dropout in the frozen column
