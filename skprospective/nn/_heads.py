"""Prediction heads f_t: one small feed-forward network per task, or one shared by all."""

import torch
from torch import nn


class FeedForwardHead(nn.Module):
    """Two-layer feed-forward head ``features -> hidden -> outputs``.

    Parameters
    ----------
    in_features : int
        Width of the backbone's feature vector.
    hidden : int
        Width of the hidden layer (ReLU).
    out_features : int
        Number of predicted joint angles.

    Examples
    --------
    >>> import torch
    >>> FeedForwardHead(32, 16, 2)(torch.zeros(5, 32)).shape
    torch.Size([5, 2])
    """

    def __init__(self, in_features, hidden, out_features):
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(in_features, hidden), nn.ReLU(), nn.Linear(hidden, out_features)
        )

    def forward(self, z):
        """Outputs of the head.

        Parameters
        ----------
        z : Tensor of shape (batch, in_features)
            Backbone features.

        Returns
        -------
        out : Tensor of shape (batch, out_features)
            The head's predictions (scaled units inside the estimators).
        """
        return self.net(z)


class MultiTaskNet(nn.Module):
    """f = f_t o f_s: a shared backbone followed by the head of each sample's task.

    Heads are added with :meth:`add_task` the first time a task is seen; with
    ``shared_head=True`` a single head serves every task (the ablation of the paper).

    Parameters
    ----------
    backbone : nn.Module
        Maps ``(batch, window, n_features)`` to ``(batch, backbone.out_features)``.
    n_outputs : int
    head_hidden : int, default=32
    shared_head : bool, default=False

    Examples
    --------
    >>> import torch
    >>> from skprospective.nn import TCNBackbone
    >>> net = MultiTaskNet(TCNBackbone(3, 8), n_outputs=1)
    >>> net.add_task(); net.add_task()
    >>> net(torch.zeros(4, 8, 3), torch.tensor([0, 1, 1, 0])).shape
    torch.Size([4, 1])
    """

    def __init__(self, backbone, n_outputs, head_hidden=32, shared_head=False):
        super().__init__()
        self.backbone = backbone
        self.n_outputs = n_outputs
        self.head_hidden = head_hidden
        self.shared_head = shared_head
        self.heads = nn.ModuleList()
        self.n_tasks = 0

    def _new_head(self):
        return FeedForwardHead(self.backbone.out_features, self.head_hidden, self.n_outputs)

    def add_task(self, copy_last=False):
        """Register one more task; creates its head unless the head is shared.

        Parameters
        ----------
        copy_last : bool, default=False
            Start the new head as a copy of the last head (when there is one) instead
            of a random initialisation.
        """
        if not self.shared_head or len(self.heads) == 0:
            # Drawn either way, so a copy leaves the random stream (batch order) as it was.
            head = self._new_head()
            if copy_last and len(self.heads):
                head.load_state_dict(self.heads[-1].state_dict())
            self.heads.append(head)
        self.n_tasks += 1

    @property
    def task_aware_backbone(self):
        """Whether the backbone needs each sample's task (e.g. progressive columns)."""
        return getattr(self.backbone, "task_aware", False)

    def features(self, windows, task=None):
        """Backbone features f_s(window); ``task`` only for task-aware backbones.

        Parameters
        ----------
        windows : Tensor of shape (batch, window, n_features)
            Causal windows, oldest row first.
        task : Tensor of shape (batch,) of int, default=None
            Task index of each window; needed by task-aware backbones only
            (:class:`ProgressiveColumns`).

        Returns
        -------
        features : Tensor of shape (batch, out_features)
            One feature vector per window.
        """
        if self.task_aware_backbone:
            return self.backbone(windows, task)
        return self.backbone(windows)

    def forward(self, windows, task):
        """Predictions of each window's own task head.

        Parameters
        ----------
        windows : Tensor of shape (batch, window, n_features)
            Causal windows, oldest row first.
        task : Tensor of shape (batch,) of int
            Task index of each window (its head; ignored with a shared head).

        Returns
        -------
        out : Tensor of shape (batch, n_outputs)
            The predictions, in the estimator's scaled units.
        """
        z = self.features(windows, task)
        if len(self.heads) == 1:
            return self.heads[0](z)
        # A few tiny heads: evaluating all and gathering beats per-task masking on CPU.
        outs = torch.stack([head(z) for head in self.heads], dim=1)
        return outs[torch.arange(z.shape[0]), task]
