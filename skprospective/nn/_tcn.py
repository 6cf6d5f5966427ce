"""Temporal convolution network backbone: dilated causal 1-D convolutions in residual blocks."""

import torch
from torch import nn


class CausalConv1d(nn.Conv1d):
    """1-D convolution that only looks at the present and the past (left padding)."""

    def __init__(self, in_channels, out_channels, kernel_size, dilation=1):
        super().__init__(in_channels, out_channels, kernel_size, dilation=dilation)
        self.left_pad = (kernel_size - 1) * dilation

    def forward(self, x):
        return super().forward(nn.functional.pad(x, (self.left_pad, 0)))

    def valid(self, x):
        """The convolution without padding: ``left_pad`` fewer outputs, each the same."""
        return super().forward(x)


class TemporalBlock(nn.Module):
    """Two causal convolutions with ReLU and a residual connection."""

    def __init__(self, in_channels, out_channels, kernel_size, dilation, dropout=0.0):
        super().__init__()
        self.conv1 = CausalConv1d(in_channels, out_channels, kernel_size, dilation)
        self.conv2 = CausalConv1d(out_channels, out_channels, kernel_size, dilation)
        # Dropout's RNG is a large share of a small TCN's step on CPU: only build it when asked.
        self.dropout = nn.Dropout(dropout) if dropout > 0 else nn.Identity()
        self.skip = (
            nn.Conv1d(in_channels, out_channels, 1) if in_channels != out_channels else nn.Identity()
        )

    def forward(self, x):
        out = self.dropout(torch.relu(self.conv1(x)))
        out = self.dropout(torch.relu(self.conv2(out)))
        return torch.relu(out + self.skip(x))

    def valid(self, x):
        """The block on the positions whose inputs all lie inside ``x`` (no padding).

        Returns ``conv1.left_pad + conv2.left_pad`` fewer positions than ``forward``; the
        ones it returns equal ``forward``'s last ones wherever ``forward`` used no padding.
        """
        out = self.dropout(torch.relu(self.conv1.valid(x)))
        out = self.dropout(torch.relu(self.conv2.valid(out)))
        return torch.relu(out + self.skip(x)[..., self.conv1.left_pad + self.conv2.left_pad:])


class TCNBackbone(nn.Module):
    """Shared backbone f_s: a causal window ``(batch, window, n_features)`` -> features.

    The feature vector is the last time step of the top block, whose receptive
    field is ``1 + 2 * (kernel_size - 1) * (2 ** n_blocks - 1)`` samples
    (``receptive_field``). When the window is at least that long, only the positions that
    reach the last one are computed (the oldest rows of a longer window cannot change the
    features, and no padding reaches them): the same features and gradients as computing
    every position (with ``dropout``, other random masks), in a faster training step
    (``benchmarks/training_speed/`` measures it).

    Parameters
    ----------
    n_features : int
        Sensor channels per time step.
    window : int
        Length of the causal windows it will see; at least ``receptive_field`` computes
        only the positions that reach the present row (``crop``).
    channels : int, default=32
        Channels of every block; also the size of the output feature vector.
    n_blocks : int, default=3
        Residual blocks, with dilations 1, 2, 4, ...
    kernel_size : int, default=3
    dropout : float, default=0.0

    Examples
    --------
    >>> import torch
    >>> net = TCNBackbone(n_features=4, window=16)
    >>> net(torch.zeros(2, 16, 4)).shape
    torch.Size([2, 32])
    """

    def __init__(self, n_features, window, channels=32, n_blocks=3, kernel_size=3, dropout=0.0):
        super().__init__()
        blocks = []
        for i in range(n_blocks):
            blocks.append(
                TemporalBlock(
                    n_features if i == 0 else channels, channels, kernel_size, 2**i, dropout
                )
            )
        self.blocks = nn.Sequential(*blocks)
        self.out_features = channels
        self.receptive_field = 1 + 2 * (kernel_size - 1) * (2**n_blocks - 1)
        # Decided from the declared window, not the input's shape, so tracing for ONNX
        # records one path without a data-dependent branch.
        self.crop = window >= self.receptive_field

    def forward(self, x):
        """Features of each window: the top block's output at the present row.

        Parameters
        ----------
        x : Tensor of shape (batch, window, n_features)
            Causal windows, oldest row first (the last row is the present).

        Returns
        -------
        features : Tensor of shape (batch, out_features)
            One feature vector per window.
        """
        if not self.crop:  # the padding reaches the present row
            return self._every_position(x)
        # (batch, window, features) -> (batch, features, window) for Conv1d
        h = x.transpose(1, 2)[..., -self.receptive_field:]
        for block in self.blocks:
            h = block.valid(h)
        return h[:, :, -1]

    def _every_position(self, x):
        """The features with every window position computed (padded): the path of windows
        shorter than the receptive field, and the reference the crop must equal."""
        return self.blocks(x.transpose(1, 2))[:, :, -1]
