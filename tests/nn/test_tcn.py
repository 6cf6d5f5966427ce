"""TCNBackbone: its feature depends on exactly its receptive field."""

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from skprospective.nn import TCNBackbone, make_backbone
from tests.nn.helpers import changed_positions, tcn_receptive_field


def test_tcn_feature_depends_exactly_on_its_receptive_field():
    # With the defaults (3 blocks, kernel 3) the receptive field is 29 < window 32:
    # the three oldest rows of a 32-window are ignored, exactly.
    torch.manual_seed(0)
    net = make_backbone("tcn", 12, 32)
    field = tcn_receptive_field()
    assert field == 29
    assert changed_positions(net, 32, 12) == list(range(32 - field, 32))


@settings(max_examples=25, deadline=None)
@given(n_blocks=st.integers(1, 3), kernel_size=st.integers(2, 4),
       extra=st.integers(0, 8), n_features=st.integers(1, 5), seed=st.integers(0, 1000))
def test_cropped_forward_gives_the_features_and_gradients_of_every_position(
        n_blocks, kernel_size, extra, n_features, seed):
    # Training computes only the receptive field's positions; it must be the same model.
    torch.manual_seed(seed)
    window = tcn_receptive_field(n_blocks, kernel_size) + extra
    net = TCNBackbone(n_features, window, channels=4, n_blocks=n_blocks,
                      kernel_size=kernel_size)
    assert net.receptive_field == tcn_receptive_field(n_blocks, kernel_size) and net.crop
    x = torch.randn(5, window, n_features)
    cropped, full = net(x), net._every_position(x)
    torch.testing.assert_close(cropped, full, rtol=1e-6, atol=1e-6)
    grads = []
    for features in (cropped, full):
        net.zero_grad()
        features.pow(2).sum().backward(retain_graph=True)
        grads.append([p.grad.clone() for p in net.parameters()])
    for a, b in zip(*grads):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)


def test_window_shorter_than_the_receptive_field_keeps_the_padding():
    # Below the receptive field the zero padding reaches the present row: no crop.
    torch.manual_seed(0)
    net = TCNBackbone(3, 16)
    assert net.receptive_field == 29 and not net.crop
    x = torch.randn(4, 16, 3)
    assert torch.equal(net(x), net._every_position(x))
    # A window of exactly the receptive field is cropped to nothing: the long one's feature.
    long = torch.randn(4, 40, 3)
    cropping = TCNBackbone(3, 29)
    cropping.load_state_dict(net.state_dict())
    torch.testing.assert_close(cropping(long[:, -29:]), net._every_position(long),
                               rtol=1e-6, atol=1e-6)
