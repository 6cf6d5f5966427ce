"""TransformerBackbone: causal on torch's fast path, aligned to the present, validated."""

import pytest
import torch

from skprospective.nn import TransformerBackbone, make_backbone
from skprospective.nn._transformer import sinusoidal_encoding
from tests.nn.helpers import SMALL


def test_transformer_is_causal_in_eval_mode_fast_path():
    # Without grad, torch takes its fused encoder path: it must honour the mask too.
    torch.manual_seed(0)
    net = make_backbone("transformer", 3, 16, **SMALL["transformer"]).eval()
    x = torch.randn(4, 16, 3)
    perturbed = x.clone()
    perturbed[:, 9] += 1.0
    with torch.no_grad():
        base, out = net.forward_sequence(x), net.forward_sequence(perturbed)
    assert torch.equal(out[:, :9], base[:, :9])
    assert not torch.equal(out[:, 9], base[:, 9])


def test_transformer_shorter_input_aligned_to_present_and_longer_rejected():
    torch.manual_seed(0)
    net = TransformerBackbone(3, 8, d_model=8, nhead=2, positional="learned")
    assert net(torch.randn(2, 5, 3)).shape == (2, 8)
    # The present row gets the same (last) encoding whatever the length.
    x = torch.randn(1, 1, 3)
    expected = net.encoder(net.input_proj(x) + net.position[-1:])
    assert torch.allclose(net(x), expected[:, -1])
    with pytest.raises(ValueError, match="more than window"):
        net(torch.randn(2, 9, 3))


def test_transformer_rejects_bad_configuration():
    with pytest.raises(ValueError, match="multiple of nhead"):
        TransformerBackbone(3, 8, d_model=10, nhead=4)
    with pytest.raises(ValueError, match="positional"):
        TransformerBackbone(3, 8, positional="rotary")


def test_sinusoidal_encoding_values():
    enc = sinusoidal_encoding(4, 5)  # odd width: last column is a sine
    assert torch.allclose(enc[0], torch.tensor([0.0, 1.0, 0.0, 1.0, 0.0]))
    assert torch.allclose(enc[:, 0], torch.sin(torch.arange(4.0)))
    assert torch.allclose(enc[:, 1], torch.cos(torch.arange(4.0)))
