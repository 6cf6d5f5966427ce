"""Transformer backbone: causally masked self-attention over the window, read out at the present."""

import math

import torch
from torch import nn


def sinusoidal_encoding(length, d_model):
    """Fixed sine/cosine positional encoding, ``(length, d_model)`` (Vaswani et al., 2017).

    Examples
    --------
    >>> sinusoidal_encoding(5, 6).shape
    torch.Size([5, 6])
    """
    position = torch.arange(length, dtype=torch.float32)[:, None]
    freq = torch.exp(torch.arange(0, d_model, 2, dtype=torch.float32) * (-math.log(1e4) / d_model))
    encoding = torch.zeros(length, d_model)
    encoding[:, 0::2] = torch.sin(position * freq)
    encoding[:, 1::2] = torch.cos(position * freq[: d_model // 2])
    return encoding


class TransformerBackbone(nn.Module):
    """Shared backbone f_s: a causal window ``(batch, window, n_features)`` -> features.

    Each row is projected to ``d_model``, a positional encoding is added and a
    :class:`torch.nn.TransformerEncoder` runs with a causal mask, so position
    ``t`` attends only to rows ``<= t``. The feature vector is the output at the
    last row (the present), which sees the whole window.

    Parameters
    ----------
    n_features : int
        Sensor channels per time step.
    window : int
        Length of the causal window: the number of positional encodings. Shorter
        inputs are aligned to the present (their last row gets the last encoding).
    d_model : int, default=32
        Model width and size of the feature vector; the width searched by
        :func:`skprospective.nn.size_backbone`. Must be a multiple of ``nhead``.
    nhead : int, default=4
        Attention heads.
    num_layers : int, default=2
        Encoder layers.
    dim_feedforward : int or None, default=None
        Hidden size of each layer's feed-forward block; ``None`` means ``2 * d_model``
        (torch's default of 2048 would dwarf everything else at these sizes).
    dropout : float, default=0.0
        Dropout in the encoder layers and after the positional encoding. Off by
        default: dropout's RNG is a large share of a small model's CPU step.
    positional : {"learned", "sinusoidal"}, default="learned"
        Learned encodings add ``window * d_model`` parameters; sinusoidal ones add none.

    Attributes
    ----------
    out_features : int
        Size of the feature vector, ``d_model``.

    Examples
    --------
    >>> import torch
    >>> net = TransformerBackbone(n_features=4, window=16, d_model=8, nhead=2)
    >>> net(torch.zeros(2, 16, 4)).shape
    torch.Size([2, 8])
    """

    def __init__(
        self,
        n_features,
        window,
        d_model=32,
        nhead=4,
        num_layers=2,
        dim_feedforward=None,
        dropout=0.0,
        positional="learned",
    ):
        super().__init__()
        if d_model % nhead:
            raise ValueError(f"d_model={d_model} must be a multiple of nhead={nhead}")
        if positional not in ("learned", "sinusoidal"):
            raise ValueError(f"positional must be 'learned' or 'sinusoidal', got {positional!r}")
        self.window = window
        self.input_proj = nn.Linear(n_features, d_model)
        if positional == "learned":
            # Small init, like token embeddings: the projected input dominates at the start.
            self.position = nn.Parameter(0.02 * torch.randn(window, d_model))
        else:
            self.register_buffer("position", sinusoidal_encoding(window, d_model), persistent=False)
        self.dropout = nn.Dropout(dropout) if dropout > 0 else nn.Identity()
        layer = nn.TransformerEncoderLayer(
            d_model,
            nhead,
            dim_feedforward=2 * d_model if dim_feedforward is None else dim_feedforward,
            dropout=dropout,
            batch_first=True,
        )
        # Nested tensors only help with padding masks; disabling also silences torch's warning.
        self.encoder = nn.TransformerEncoder(layer, num_layers, enable_nested_tensor=False)
        self.register_buffer(
            "causal_mask", nn.Transformer.generate_square_subsequent_mask(window), persistent=False
        )
        self.out_features = d_model

    def forward_sequence(self, x):
        """Encoder outputs at every window position, ``(batch, length, d_model)``.

        Position ``t`` only depends on rows ``<= t`` (causal mask).

        Parameters
        ----------
        x : Tensor of shape (batch, length, n_features)
            Causal windows, oldest row first (``length`` at most ``window``).

        Returns
        -------
        outputs : Tensor of shape (batch, length, d_model)
            The encoder's output at every position.
        """
        length = x.shape[1]
        # Skipped under torch.jit.trace (the length is fixed there, and the check would warn).
        if not torch.jit.is_tracing() and length > self.window:
            raise ValueError(f"input has {length} time steps, more than window={self.window}")
        h = self.input_proj(x) + self.position[self.window - length :]
        mask = self.causal_mask[:length, :length]
        return self.encoder(self.dropout(h), mask=mask, is_causal=True)

    def forward(self, x):
        """Features of each window: the encoder's output at the present row.

        Parameters
        ----------
        x : Tensor of shape (batch, window, n_features)
            Causal windows, oldest row first (the last row is the present).

        Returns
        -------
        features : Tensor of shape (batch, out_features)
            One feature vector per window.
        """
        return self.forward_sequence(x)[:, -1]


__all__ = ["TransformerBackbone", "sinusoidal_encoding"]
