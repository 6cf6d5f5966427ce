"""MLPBackbone and LinearBackbone: flat windows of exactly the configured shape."""

import pytest
import torch

from skprospective.nn import make_backbone
from tests.nn.helpers import SMALL


@pytest.mark.parametrize("name", ["mlp", "linear"])
def test_flat_backbones_reject_other_window_shapes(name):
    net = make_backbone(name, 3, 8, **SMALL[name])
    with pytest.raises(ValueError, match=r"\(batch, 8, 3\)"):
        net(torch.zeros(2, 7, 3))
    with pytest.raises(ValueError, match=r"\(batch, 8, 3\)"):
        net(torch.zeros(2, 8, 4))
