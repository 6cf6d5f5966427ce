"""TCNBackbone: its feature depends on exactly its receptive field."""

import torch

from skprospective.nn import make_backbone
from tests.nn.helpers import changed_positions, tcn_receptive_field


def test_tcn_feature_depends_exactly_on_its_receptive_field():
    # With the defaults (3 blocks, kernel 3) the receptive field is 29 < window 32:
    # the three oldest rows of a 32-window are ignored, exactly.
    torch.manual_seed(0)
    net = make_backbone("tcn", 12, 32)
    field = tcn_receptive_field()
    assert field == 29
    assert changed_positions(net, 32, 12) == list(range(32 - field, 32))
