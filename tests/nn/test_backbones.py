"""The backbone registry and what every backbone shares: shapes, causality, dependence on the
window, gradients, determinism, dropout and tracing."""

import warnings

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torch import nn

from skprospective.nn import (
    BACKBONES,
    TCNBackbone,
    TransformerBackbone,
    get_backbone_class,
    make_backbone,
)
from tests.nn.helpers import NAMES, SMALL, changed_positions, sequence_outputs


def test_registry_holds_the_five_backbones():
    assert list(BACKBONES) == NAMES
    assert BACKBONES["tcn"] is TCNBackbone
    assert get_backbone_class("transformer") is TransformerBackbone


@pytest.mark.parametrize("name", ["gru", "TCN", "", None])
def test_unknown_backbone_lists_valid_names(name):
    with pytest.raises(ValueError, match="unknown backbone") as info:
        make_backbone(name, 3, 8)
    for valid in NAMES:
        assert repr(valid) in str(info.value)


@pytest.mark.parametrize("name", NAMES)
def test_default_size_output_shape(name):
    torch.manual_seed(0)
    net = make_backbone(name, 12, 32)
    out = net(torch.randn(5, 32, 12))
    assert out.shape == (5, net.out_features)
    assert out.dtype == torch.float32
    assert torch.isfinite(out).all()


@pytest.mark.parametrize(
    "name, kwargs",
    [
        ("tcn", SMALL["tcn"]),
        ("lstm", SMALL["lstm"]),
        ("lstm", {"hidden_size": 6, "num_layers": 2}),
        ("transformer", SMALL["transformer"]),
        ("transformer", {**SMALL["transformer"], "positional": "sinusoidal"}),
    ],
)
def test_per_position_outputs_are_causal(name, kwargs):
    # Perturbing row p must leave every output at rows < p bit-identical, and change row p.
    torch.manual_seed(0)
    net = make_backbone(name, 3, 16, **kwargs)
    x = torch.randn(4, 16, 3)
    base = sequence_outputs(net, x)
    for p in (0, 5, 11, 15):
        perturbed = x.clone()
        perturbed[:, p] += torch.randn(4, 3)
        out = sequence_outputs(net, perturbed)
        assert torch.equal(out[:, :p], base[:, :p]), f"row {p} leaked into the past"
        assert not torch.equal(out[:, p], base[:, p])
    # The feature is the last row's output.
    assert torch.equal(net(x), net.proj(base[:, -1]) if name == "lstm" else base[:, -1])


@pytest.mark.parametrize("name", ["lstm", "transformer", "mlp", "linear"])
def test_feature_depends_on_every_window_row(name):
    torch.manual_seed(0)
    net = make_backbone(name, 3, 12, **SMALL[name])
    assert changed_positions(net, 12, 3) == list(range(12))


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("extra", [{}, {"dropout": 0.1}])
def test_gradient_reaches_every_parameter(name, extra):
    torch.manual_seed(0)
    net = make_backbone(name, 3, 12, **SMALL[name], **extra)
    loss = (net(torch.randn(8, 12, 3)) * torch.randn(8, net.out_features)).sum()
    loss.backward()
    for pname, param in net.named_parameters():
        assert param.grad is not None, pname
        assert torch.isfinite(param.grad).all(), pname
        assert param.grad.abs().sum() > 0, pname


@pytest.mark.parametrize("name", NAMES)
def test_deterministic_under_manual_seed(name):
    def run():
        torch.manual_seed(123)
        net = make_backbone(name, 3, 12, **SMALL[name], dropout=0.2)
        out = net(torch.randn(4, 12, 3))  # training mode: dropout masks come from the seed too
        out.sum().backward()
        return net, out

    (net_a, out_a), (net_b, out_b) = run(), run()
    assert torch.equal(out_a, out_b)
    for (_, a), (_, b) in zip(net_a.named_parameters(), net_b.named_parameters(), strict=True):
        assert torch.equal(a, b)
        assert torch.equal(a.grad, b.grad)


@pytest.mark.parametrize("name", NAMES)
def test_dropout_only_built_when_asked(name):
    # Dropout modules (and their RNG cost) exist only for dropout > 0.
    def n_dropout(net):
        return sum(isinstance(m, nn.Dropout) for m in net.modules())

    plain = make_backbone(name, 3, 12, **SMALL[name])
    if name != "transformer":  # nn.TransformerEncoderLayer always holds (p=0) Dropout modules
        assert n_dropout(plain) == 0
    noisy = make_backbone(name, 3, 12, **SMALL[name], dropout=0.5)
    assert n_dropout(noisy) > 0
    x = torch.randn(4, 12, 3)
    assert not torch.equal(noisy(x), noisy(x))  # training mode: stochastic
    noisy.eval()
    assert torch.equal(noisy(x), noisy(x))


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=15, deadline=None)
@given(
    n_features=st.integers(1, 5),
    window=st.integers(1, 9),
    batch=st.integers(1, 3),
    seed=st.integers(0, 2**16),
)
def test_shapes_over_small_windows(name, n_features, window, batch, seed):
    torch.manual_seed(seed)
    net = make_backbone(name, n_features, window, **SMALL[name])
    out = net(torch.randn(batch, window, n_features))
    assert out.shape == (batch, net.out_features)
    assert torch.isfinite(out).all()


@pytest.mark.parametrize("name", NAMES)
def test_traces_like_the_deploy_module(name):
    # skprospective.deploy traces eval-mode modules under no_grad; our own shape checks
    # must not emit TracerWarnings there, and the trace must match eager on other batches.
    torch.manual_seed(0)
    net = make_backbone(name, 3, 12, **SMALL[name]).eval()
    with torch.no_grad(), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        traced = torch.jit.trace(net, torch.randn(1, 12, 3))
        x = torch.randn(5, 12, 3)
        assert torch.allclose(traced(x), net(x), atol=1e-6)
    ours = [w for w in caught if "skprospective" in w.filename]
    assert not ours, [str(w.message) for w in ours]
