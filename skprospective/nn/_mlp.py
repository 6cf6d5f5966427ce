"""Flattening backbones: the whole window as one vector, into an MLP or a single linear layer."""

import torch
from torch import nn


class _Flatten(nn.Module):
    """``(batch, window, n_features)`` -> ``(batch, window * n_features)``, checking the shape.

    The flat layers are tied to one window length; a clear error beats a matmul shape error.
    """

    def __init__(self, n_features, window):
        super().__init__()
        self.shape = (window, n_features)

    def forward(self, x):
        # Skipped under torch.jit.trace: the shape is fixed there, and the check would warn.
        if not torch.jit.is_tracing() and tuple(x.shape[1:]) != self.shape:
            raise ValueError(
                f"expected windows of shape (batch, {self.shape[0]}, {self.shape[1]}), "
                f"got {tuple(x.shape)}"
            )
        return x.flatten(1)


class MLPBackbone(nn.Module):
    """Shared backbone f_s: a flattened causal window -> ReLU MLP -> features.

    ``window * n_features -> hidden (-> hidden ...) -> out_features``, each
    layer followed by a ReLU (also the last: otherwise it would merge with the
    linear task head into one linear map).

    Parameters
    ----------
    n_features : int
        Sensor channels per time step.
    window : int
        Length of the causal window; inputs must have exactly this length.
    hidden : int, default=64
        Units of each hidden layer; the width searched by
        :func:`skprospective.nn.size_backbone`.
    n_hidden : int, default=1
        Hidden layers before the output layer.
    out_features : int, default=32
        Size of the feature vector.
    dropout : float, default=0.0
        Dropout after each hidden layer.

    Attributes
    ----------
    out_features : int

    Examples
    --------
    >>> import torch
    >>> net = MLPBackbone(n_features=4, window=16, hidden=8, out_features=5)
    >>> net(torch.zeros(2, 16, 4)).shape
    torch.Size([2, 5])
    """

    def __init__(self, n_features, window, hidden=64, n_hidden=1, out_features=32, dropout=0.0):
        super().__init__()
        layers = [_Flatten(n_features, window)]
        width = n_features * window
        for _ in range(n_hidden):
            layers += [nn.Linear(width, hidden), nn.ReLU()]
            # Dropout's RNG is costly on CPU: only build it when asked (as in the TCN).
            if dropout > 0:
                layers.append(nn.Dropout(dropout))
            width = hidden
        layers += [nn.Linear(width, out_features), nn.ReLU()]
        self.layers = nn.Sequential(*layers)
        self.out_features = out_features

    def forward(self, x):
        """Features of each flattened window.

        Parameters
        ----------
        x : Tensor of shape (batch, window, n_features)
            Causal windows, oldest row first (the last row is the present).

        Returns
        -------
        features : Tensor of shape (batch, out_features)
            One feature vector per window.
        """
        return self.layers(x)


class LinearBackbone(nn.Module):
    """Shared backbone f_s: a flattened causal window -> one linear layer -> features.

    With a linear task head on top the whole model is a (rank-limited) linear
    regression on the window: the paper's "Linear" baseline. Its parameter count,
    ``(window * n_features + 1) * out_features``, grows with the window, so a
    parameter budget below ``window * n_features + 1`` cannot be met.

    Parameters
    ----------
    n_features : int
        Sensor channels per time step.
    window : int
        Length of the causal window; inputs must have exactly this length.
    out_features : int, default=32
        Size of the feature vector; the width searched by
        :func:`skprospective.nn.size_backbone`.
    dropout : float, default=0.0
        Dropout on the flattened input (for a linear model, a ridge-like penalty);
        accepted so every backbone takes ``dropout``.

    Attributes
    ----------
    out_features : int

    Examples
    --------
    >>> import torch
    >>> net = LinearBackbone(n_features=4, window=16, out_features=3)
    >>> net(torch.zeros(2, 16, 4)).shape
    torch.Size([2, 3])
    """

    def __init__(self, n_features, window, out_features=32, dropout=0.0):
        super().__init__()
        self.layers = nn.Sequential(
            _Flatten(n_features, window),
            nn.Dropout(dropout) if dropout > 0 else nn.Identity(),
            nn.Linear(n_features * window, out_features),
        )
        self.out_features = out_features

    def forward(self, x):
        """Features of each flattened window (one linear map).

        Parameters
        ----------
        x : Tensor of shape (batch, window, n_features)
            Causal windows, oldest row first (the last row is the present).

        Returns
        -------
        features : Tensor of shape (batch, out_features)
            One feature vector per window.
        """
        return self.layers(x)


__all__ = ["LinearBackbone", "MLPBackbone"]
