"""Prospective (dynamics) model g_t(x_k, y_k) -> x_{k+1}."""

import torch
from torch import nn


class DynamicsModel(nn.Module):
    """MLP that predicts the next sensor sample from the current one and the joint angle.

    It predicts the increment ``x_{k+1} - x_k`` and adds it back, so an untrained
    model starts from "the state does not change".

    Parameters
    ----------
    n_features : int
    n_outputs : int
        Size of the joint-angle vector ``y_k``.
    hidden : int, default=64
    history : int, default=1
        Number of past samples it sees: with ``history > 1``, ``x`` is a window
        ``(batch, history, n_features)`` ending at ``x_k`` (oldest first).

    Examples
    --------
    >>> import torch
    >>> g = DynamicsModel(n_features=4, n_outputs=1)
    >>> g(torch.zeros(3, 4), torch.zeros(3, 1)).shape
    torch.Size([3, 4])
    >>> DynamicsModel(4, 1, history=5)(torch.zeros(3, 5, 4), torch.zeros(3, 1)).shape
    torch.Size([3, 4])
    """

    def __init__(self, n_features, n_outputs, hidden=64, history=1):
        super().__init__()
        self.history = history
        self.net = nn.Sequential(
            nn.Linear(history * n_features + n_outputs, hidden),
            nn.ReLU(),
            nn.Linear(hidden, hidden),
            nn.ReLU(),
            nn.Linear(hidden, n_features),
        )

    def forward(self, x, y):
        """Predicted next sample ``x + net([x, y])``.

        Parameters
        ----------
        x : Tensor of shape (batch, n_features) or (batch, history, n_features)
            The current sample, or the last ``history`` samples (newest last).
        y : Tensor of shape (batch, n_outputs)
            The joint angle commanded at the current sample.

        Returns
        -------
        x_next : Tensor of shape (batch, n_features)
            The predicted next sample.
        """
        if x.dim() == 3:
            # A window of history: predict the increment from its newest sample.
            return x[:, -1] + self.net(torch.cat([x.flatten(1), y], dim=1))
        return x + self.net(torch.cat([x, y], dim=1))
