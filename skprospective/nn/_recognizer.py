"""Mode recognisers: which task (locomotion mode) a causal window comes from."""

import torch
from torch import nn

from ._tcn import TCNBackbone


class FeatureClassifier(nn.Module):
    """Task logits from the shared backbone's features: ``features -> hidden -> n_tasks``.

    It reuses the features the regression already computes, so in a streaming loop it costs
    one small MLP per step.

    Parameters
    ----------
    in_features : int
        Size of the backbone's feature vector.
    n_tasks : int
        Number of tasks (classes).
    hidden : int, default=32
        Hidden width.

    Examples
    --------
    >>> import torch
    >>> FeatureClassifier(32, 4)(torch.zeros(5, 32)).shape
    torch.Size([5, 4])
    """

    def __init__(self, in_features, n_tasks, hidden=32):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(in_features, hidden), nn.ReLU(),
                                 nn.Linear(hidden, n_tasks))

    def forward(self, features):
        """Task logits.

        Parameters
        ----------
        features : Tensor of shape (batch, in_features)
            Backbone features of the windows.

        Returns
        -------
        logits : Tensor of shape (batch, n_tasks)
            Unnormalised log-probabilities of each task.
        """
        return self.net(features)


class WindowClassifier(nn.Module):
    """Task logits straight from the causal windows: a small TCN of its own and a linear layer.

    Independent of the regression's backbone (its features never drift with new tasks),
    at the price of a second network per step.

    Parameters
    ----------
    n_features : int
        Sensor channels per time step.
    window : int
        Length of the causal window.
    n_tasks : int
        Number of tasks (classes).
    channels : int, default=16
        Channels of the TCN.

    Examples
    --------
    >>> import torch
    >>> WindowClassifier(3, 16, 4)(torch.zeros(5, 16, 3)).shape
    torch.Size([5, 4])
    """

    def __init__(self, n_features, window, n_tasks, channels=16):
        super().__init__()
        self.backbone = TCNBackbone(n_features, window, channels=channels, n_blocks=3)
        self.out = nn.Linear(channels, n_tasks)

    def forward(self, windows):
        """Task logits.

        Parameters
        ----------
        windows : Tensor of shape (batch, window, n_features)
            Scaled causal windows.

        Returns
        -------
        logits : Tensor of shape (batch, n_tasks)
            Unnormalised log-probabilities of each task.
        """
        return self.out(torch.relu(self.backbone(windows)))


__all__ = ["FeatureClassifier", "WindowClassifier"]
