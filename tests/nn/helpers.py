"""Backbone-test helpers: small sizes for every backbone and what their outputs depend on."""

import torch

from skprospective.nn import TCNBackbone

NAMES = ["tcn", "lstm", "transformer", "mlp", "linear"]

# Small widths keep every test fast; the default sizes get their own shape test.
SMALL = {
    "tcn": {"channels": 6, "n_blocks": 2},
    "lstm": {"hidden_size": 6, "out_features": 4},
    "transformer": {"d_model": 8, "nhead": 2, "num_layers": 2},
    "mlp": {"hidden": 10, "out_features": 6},
    "linear": {"out_features": 5},
}


def tcn_receptive_field(n_blocks=3, kernel_size=3):
    """As documented in TCNBackbone: two causal convs per block, dilations 1, 2, 4, ..."""
    return 1 + 2 * (kernel_size - 1) * (2**n_blocks - 1)


def sequence_outputs(net, x):
    """Per-position outputs of the backbones that compute one per window row."""
    if isinstance(net, TCNBackbone):
        # TCNBackbone has no forward_sequence; its blocks are the per-position map.
        return net.blocks(x.transpose(1, 2)).transpose(1, 2)
    return net.forward_sequence(x)


def changed_positions(net, window, n_features):
    """Window rows whose perturbation changes the (last-row) feature vector."""
    x = torch.randn(6, window, n_features)
    base = net(x)
    changed = []
    for p in range(window):
        perturbed = x.clone()
        perturbed[:, p] += torch.randn(6, n_features)
        if not torch.equal(net(perturbed), base):
            changed.append(p)
    return changed
