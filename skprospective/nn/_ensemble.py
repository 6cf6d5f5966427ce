"""Dynamics-model ensembles and the multi-step rollout used to train a dynamics model."""

import torch
from torch import nn


class DynamicsEnsemble(nn.Module):
    """Several dynamics models ``g(x, y) -> x_next``: their mean, and how much they disagree.

    Where the members agree the data pinned them down; where they disagree an imagined
    state has left the recordings (the idea of probabilistic ensembles in model-based RL,
    Chua et al., 2018), so an imagined rollout can stop there.

    Parameters
    ----------
    members : list of nn.Module
        Each called as ``member(x, y)``.

    Examples
    --------
    >>> import torch
    >>> from skprospective.nn import DynamicsModel
    >>> g = DynamicsEnsemble([DynamicsModel(4, 1), DynamicsModel(4, 1)])
    >>> g(torch.zeros(3, 4), torch.zeros(3, 1)).shape, g.disagreement(
    ...     torch.zeros(3, 4), torch.zeros(3, 1)).shape
    (torch.Size([3, 4]), torch.Size([3]))
    """

    def __init__(self, members):
        super().__init__()
        self.members = nn.ModuleList(members)

    def predictions(self, x, y):
        """Every member's next sample, ``(n_members, batch, n_features)``.

        Parameters
        ----------
        x : Tensor
            Current samples (or windows of history), as the members take them.
        y : Tensor of shape (batch, n_outputs)
            Joint angles.

        Returns
        -------
        predictions : Tensor of shape (n_members, batch, n_features)
            One prediction per member.
        """
        return torch.stack([member(x, y) for member in self.members])

    def forward(self, x, y):
        """The members' mean next sample.

        Parameters
        ----------
        x : Tensor
            Current samples (or windows of history).
        y : Tensor of shape (batch, n_outputs)
            Joint angles.

        Returns
        -------
        x_next : Tensor of shape (batch, n_features)
            Mean prediction.
        """
        return self.predictions(x, y).mean(0)

    def disagreement(self, x, y):
        """Spread of the members: their standard deviation, averaged over the features.

        Parameters
        ----------
        x : Tensor
            Current samples (or windows of history).
        y : Tensor of shape (batch, n_outputs)
            Joint angles.

        Returns
        -------
        spread : Tensor of shape (batch,)
            In the units of the (standardised) features.
        """
        return self.predictions(x, y).std(0, unbiased=False).mean(-1)


class Rollout(nn.Module):
    """A one-step model unrolled on recorded angles: the multi-step training loss.

    ``forward(x, y)`` starts from ``x`` (the first sample) and applies ``step`` once per
    recorded angle in ``y``, feeding each prediction back in, so that a loss on all
    predicted samples penalises drift over the horizon the model will be used at.

    Parameters
    ----------
    step : nn.Module
        ``step(x, y) -> x_next``.

    Examples
    --------
    >>> import torch
    >>> from skprospective.nn import DynamicsModel
    >>> Rollout(DynamicsModel(4, 1))(torch.zeros(3, 4), torch.zeros(3, 5, 1)).shape
    torch.Size([3, 5, 4])
    """

    def __init__(self, step):
        super().__init__()
        self.step = step

    def forward(self, x, y):
        """Predicted samples after each recorded angle.

        Parameters
        ----------
        x : Tensor of shape (batch, n_features)
            Starting samples.
        y : Tensor of shape (batch, steps, n_outputs)
            Recorded angles, one per step.

        Returns
        -------
        x_next : Tensor of shape (batch, steps, n_features)
            The rolled-out samples.
        """
        out = []
        for r in range(y.shape[1]):
            x = self.step(x, y[:, r])
            out.append(x)
        return torch.stack(out, dim=1)


__all__ = ["DynamicsEnsemble", "Rollout"]
