"""LSTM backbone: a recurrent network read out at the present (last) time step."""

from torch import nn


class LSTMBackbone(nn.Module):
    """Shared backbone f_s: a causal window ``(batch, window, n_features)`` -> features.

    The window is run oldest-first through a batch-first :class:`torch.nn.LSTM`;
    the feature vector is the top layer's hidden output at the last row (the
    present), optionally followed by a linear projection.

    Parameters
    ----------
    n_features : int
        Sensor channels per time step.
    window : int
        Length of the causal window (kept for the common backbone signature;
        the LSTM itself accepts any length).
    hidden_size : int, default=64
        Hidden units per layer; the width searched by
        :func:`skprospective.nn.size_backbone`.
    num_layers : int, default=1
        Stacked LSTM layers.
    out_features : int or None, default=None
        Size of a linear projection of the last hidden output; ``None`` means no
        projection and ``out_features == hidden_size``.
    dropout : float, default=0.0
        Dropout between stacked layers (as in :class:`torch.nn.LSTM`) and on the
        last hidden output.

    Attributes
    ----------
    out_features : int
        Size of the feature vector returned by :meth:`forward`.

    Examples
    --------
    >>> import torch
    >>> net = LSTMBackbone(n_features=4, window=16, hidden_size=8)
    >>> net(torch.zeros(2, 16, 4)).shape
    torch.Size([2, 8])
    >>> LSTMBackbone(4, 16, hidden_size=8, out_features=3)(torch.zeros(2, 16, 4)).shape
    torch.Size([2, 3])
    """

    def __init__(
        self, n_features, window, hidden_size=64, num_layers=1, out_features=None, dropout=0.0
    ):
        super().__init__()
        self.window = window
        # nn.LSTM warns for inter-layer dropout with a single layer: only pass it when it applies.
        self.lstm = nn.LSTM(
            n_features,
            hidden_size,
            num_layers=num_layers,
            batch_first=True,
            dropout=dropout if num_layers > 1 else 0.0,
        )
        # Dropout's RNG is costly on CPU: only build it when asked (as in the TCN).
        self.dropout = nn.Dropout(dropout) if dropout > 0 else nn.Identity()
        if out_features is None:
            self.proj = nn.Identity()
            self.out_features = hidden_size
        else:
            self.proj = nn.Linear(hidden_size, out_features)
            self.out_features = out_features

    def forward_sequence(self, x):
        """Top-layer hidden outputs at every window position, ``(batch, window, hidden_size)``.

        Before dropout and projection; position ``t`` only depends on rows ``<= t``.

        Parameters
        ----------
        x : Tensor of shape (batch, window, n_features)
            Causal windows, oldest row first.

        Returns
        -------
        outputs : Tensor of shape (batch, window, hidden_size)
            The top layer's hidden output at every position.
        """
        return self.lstm(x)[0]

    def forward(self, x):
        """Features of each window: the top layer's output at the present row.

        Parameters
        ----------
        x : Tensor of shape (batch, window, n_features)
            Causal windows, oldest row first (the last row is the present).

        Returns
        -------
        features : Tensor of shape (batch, out_features)
            One feature vector per window.
        """
        last = self.forward_sequence(x)[:, -1]
        return self.proj(self.dropout(last))


__all__ = ["LSTMBackbone"]
