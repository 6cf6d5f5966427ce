"""A deployable module: backbone and one head with the input/output scaling baked in."""

import torch
from torch import nn


class InferenceModule(nn.Module):
    """Raw sensor windows -> raw joint angles through one task's head.

    The estimators standardise inputs and targets; this module folds that scaling
    around the network, so a device feeds it raw windows and gets raw angles.

    Parameters
    ----------
    network : MultiTaskNet
        Backbone and heads (shared with the caller: deep-copy it first to detach).
    task_index : int
        Which head (ignored with a shared head).
    x_mean, x_scale : array-like of shape (n_features,)
        Input standardisation: ``scaled = (raw - x_mean) / x_scale``.
    y_mean, y_scale : array-like of shape (n_outputs,)
        Output standardisation: ``raw = scaled * y_scale + y_mean``.

    Examples
    --------
    >>> import torch
    >>> from skprospective.nn import MultiTaskNet, TCNBackbone
    >>> net = MultiTaskNet(TCNBackbone(2, 8, channels=4), n_outputs=1); net.add_task()
    >>> module = InferenceModule(net, 0, [0.0, 0.0], [1.0, 1.0], [10.0], [2.0]).eval()
    >>> module(torch.zeros(3, 8, 2)).shape
    torch.Size([3, 1])
    """

    def __init__(self, network, task_index, x_mean, x_scale, y_mean, y_scale):
        super().__init__()
        self.backbone = network.backbone
        self.task_aware = network.task_aware_backbone
        self.task_index = int(task_index)
        self.head = network.heads[0 if network.shared_head else self.task_index]
        for name, value in (("x_mean", x_mean), ("x_scale", x_scale),
                            ("y_mean", y_mean), ("y_scale", y_scale)):
            self.register_buffer(name, torch.as_tensor(value, dtype=torch.float32))

    def forward(self, windows):
        """Raw joint angles of raw sensor windows.

        Parameters
        ----------
        windows : Tensor of shape (batch, window, n_features)
            Raw (unscaled) causal windows, float32, oldest row first.

        Returns
        -------
        angles : Tensor of shape (batch, n_outputs)
            Raw joint angles (the target's units) of the task this module serves.
        """
        x = (windows - self.x_mean) / self.x_scale
        if self.task_aware and hasattr(self.backbone, "column_features"):
            # Progressive columns: a static number of columns (the task's and those before
            # it), so the module traces and exports without data-dependent shapes.
            z = self.backbone.column_features(x, self.task_index + 1)[self.task_index]
        elif self.task_aware:
            z = self.backbone(x, torch.full((x.shape[0],), self.task_index, dtype=torch.long))
        else:
            z = self.backbone(x)
        return self.head(z) * self.y_scale + self.y_mean
