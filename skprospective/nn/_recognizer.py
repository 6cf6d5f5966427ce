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

    # What it reads: the backbone's features (the other kinds read the scaled windows).
    reads_windows = False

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

    reads_windows = True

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


def window_statistics(windows):
    """Per-channel summary of causal windows: mean, sd, newest value, minimum, maximum.

    Parameters
    ----------
    windows : Tensor of shape (batch, window, n_features)

    Returns
    -------
    statistics : Tensor of shape (batch, 5 * n_features)
    """
    mean = windows.mean(dim=1)
    sd = torch.sqrt(((windows - mean[:, None]) ** 2).mean(dim=1) + 1e-6)
    return torch.cat([mean, sd, windows[:, -1], windows.amin(dim=1), windows.amax(dim=1)],
                     dim=1)


#: (length, window) -> the sub-window index of :func:`_sub_window_index`.
_SUB_WINDOW_INDEX = {}


def _sub_window_index(length, window):
    """Row ``j`` holds the positions ``j ... j + length - 1`` of sub-window ``j``.

    Built once per shape (a streaming step asks for it every sample), but only a plain
    tensor is kept: inside ``torch.export`` or an ONNX export ``arange`` returns the
    tracer's fake tensor, which eager calls after the export must not reuse.
    """
    index = _SUB_WINDOW_INDEX.get((length, window))
    if index is None:
        positions = window - length + 1
        with torch.inference_mode(False):  # a plain tensor, usable outside inference mode too
            index = torch.arange(length)[None, :] + torch.arange(positions)[:, None]
        if type(index) is torch.Tensor:
            _SUB_WINDOW_INDEX[(length, window)] = index
    return index


def sliding_statistics(windows, length):
    """:func:`window_statistics` of every ``length``-sample sub-window, averaged over them.

    The ``window - length + 1`` sub-windows end at each position of the window from
    ``length - 1`` on. They are gathered with one constant index (in an artifact: one
    ``Gather``, then the same reductions as the whole window's); onnxruntime's 1-D
    pooling operators cost several times as much at this size
    (``benchmarks/task_free_latency/results.md``).

    Parameters
    ----------
    windows : Tensor of shape (batch, window, n_features)
    length : int
        Samples per sub-window, ``1 <= length <= window``.

    Returns
    -------
    statistics : Tensor of shape (batch, 5 * n_features)

    Examples
    --------
    >>> import torch
    >>> windows = torch.randn(2, 6, 3)
    >>> torch.allclose(sliding_statistics(windows, 6), window_statistics(windows), atol=1e-6)
    True
    """
    sub = windows[:, _sub_window_index(length, windows.shape[1])]
    # sub: (batch, positions, length, n_features)
    mean = sub.mean(dim=2)
    centred = sub - mean[:, :, None]
    sd = torch.sqrt((centred * centred).mean(dim=2) + 1e-6)
    stats = torch.cat([mean, sd, sub[:, :, length - 1], sub.amin(dim=2), sub.amax(dim=2)],
                      dim=2)  # (batch, positions, 5 * n_features)
    return stats.mean(dim=1)


def summary_statistics(windows, length=None):
    """What a :class:`SummaryClassifier` of sub-window ``length`` summarises of ``windows``:
    :func:`window_statistics` of the whole window (``length`` None, or not shorter than
    the window), else :func:`sliding_statistics`."""
    if length is None or length >= windows.shape[1]:
        return window_statistics(windows)
    return sliding_statistics(windows, length)


class SummaryClassifier(nn.Module):
    """Task logits from a linear model of the window's per-channel summary statistics.

    A linear classifier (the estimator fits it as a shrinkage LDA or a multinomial
    logistic regression, ``recognizer_classifier``) of each channel's mean, sd, newest
    value, minimum and maximum over the window (standardised with the statistics of the
    training windows, stored as buffers). Few parameters, so it generalises from a few
    trials per mode, where a network on the features or on the raw window fits the trials
    themselves (``benchmarks/task_free/results.md`` compares them); independent of the
    regression's backbone, so new tasks do not shift its inputs.

    With ``clip``, each standardised statistic is limited to ``±clip`` (training sds from
    the training mean) before the linear layer: a linear classifier extrapolates, so one
    channel's glitch (a spike 39 sds out, as on a held-out OpenCap sit-to-stand) would
    otherwise outvote every other channel and switch the mode.

    With ``length``, the statistics are those of ``length``-sample sub-windows: the model
    is fitted on the newest ``length`` samples of each training window, and a window's
    logits are the mean of its sub-windows' logits (the logits are affine in the
    statistics, so that is the model applied to the sub-windows' statistics averaged over
    the window). Its softmax is the normalised geometric mean of the sub-windows'
    probabilities: evidence pooled over the whole window from summaries that each mix
    less of a previous activity.

    Parameters
    ----------
    n_features : int
        Sensor channels per time step.
    n_tasks : int
        Number of tasks (classes).
    length : int or None, default=None
        Samples per summarised sub-window; None summarises the whole window (or span).
    span : int or None, default=None
        Read only the newest ``span`` samples of each window (its sub-windows, or its
        one summary); None reads the whole window. The span the evidence covers is
        what sets how soon the recogniser follows a change of mode.
    clip : float or None, default=None
        Limit of each standardised statistic, in training sds; None: no limit. The
        linear layer is fitted on the statistics as they are (``fit_scaling`` returns
        them unlimited), and the limit applies when the model runs.

    Examples
    --------
    >>> import torch
    >>> module = SummaryClassifier(3, 4)
    >>> module.fit_scaling(torch.randn(50, 16, 3)).shape
    torch.Size([50, 15])
    >>> module(torch.zeros(5, 16, 3)).shape
    torch.Size([5, 4])
    >>> SummaryClassifier(3, 4, length=8)(torch.zeros(5, 16, 3)).shape
    torch.Size([5, 4])
    >>> SummaryClassifier(3, 4, length=4, span=8)(torch.zeros(5, 16, 3)).shape
    torch.Size([5, 4])
    >>> SummaryClassifier(3, 4, clip=6.0)(torch.zeros(5, 16, 3)).shape
    torch.Size([5, 4])
    """

    reads_windows = True

    def __init__(self, n_features, n_tasks, length=None, span=None, clip=None):
        super().__init__()
        for name, value in (("length", length), ("span", span)):
            if value is not None and int(value) < 1:
                raise ValueError(f"{name} must be a positive number of samples, got {value}.")
        if clip is not None and not float(clip) > 0:
            raise ValueError(f"clip must be a positive number of sds or None, got {clip}.")
        self.length = None if length is None else int(length)
        self.span = None if span is None else int(span)
        self.clip = None if clip is None else float(clip)
        self.register_buffer("stat_mean", torch.zeros(5 * n_features))
        self.register_buffer("stat_scale", torch.ones(5 * n_features))
        self.out = nn.Linear(5 * n_features, n_tasks)

    def fit_scaling(self, windows, batch=4096):
        """Standardise the statistics by their mean and sd over ``windows``.

        Parameters
        ----------
        windows : Tensor of shape (n, window, n_features)
            The (scaled) training windows.
        batch : int, default=4096
            Windows summarised at a time (bounds the memory of the intermediate).

        Returns
        -------
        standardised : Tensor of shape (n, 5 * n_features)
            The windows' standardised statistics (of their newest ``length`` samples
            when ``length`` is set, else of the newest ``span``): what the linear layer
            ``out`` is fitted on, so that training need not recompute them every epoch.
        """
        newest = [n for n in (self.length, self.span) if n is not None]
        if newest:
            windows = windows[:, -min(newest):]
        with torch.no_grad():
            stats = torch.cat([window_statistics(windows[i:i + batch])
                               for i in range(0, len(windows), batch)])
            self.stat_mean.copy_(stats.mean(dim=0))
            sd = stats.std(dim=0)
            self.stat_scale.copy_(torch.where(sd > 1e-6, sd, torch.ones_like(sd)))
            return (stats - self.stat_mean) / self.stat_scale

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
        if self.span is not None:
            windows = windows[:, -self.span:]
        standardised = (summary_statistics(windows, self.length) - self.stat_mean) / self.stat_scale
        if self.clip is not None:
            standardised = standardised.clamp(-self.clip, self.clip)
        return self.out(standardised)


def _channel_statistics(xt, eps):
    """Mean, sd, newest value, minimum and maximum of each channel, ``(..., F, L) -> (...,
    F, 5)``, the mean and the sd from one layer-norm reduction (in ONNX one
    ``LayerNormalization`` node with its mean and inverse-sd outputs, where the explicit
    formula takes six nodes)."""
    length = xt.shape[-1]
    _, mean, rstd = torch.ops.aten.native_layer_norm(xt, [length], None, None, eps)
    return torch.cat([mean, torch.reciprocal(rstd), xt[..., length - 1:],
                      xt.amin(dim=-1, keepdim=True), xt.amax(dim=-1, keepdim=True)], dim=-1)


class FoldedSummaryClassifier(nn.Module):
    """A fitted :class:`SummaryClassifier` rewritten for one inference step per sample.

    The same logits (up to float32 rounding) with fewer operations, because a device
    artifact runs every operation once per control tick and, at this size, each costs
    onnxruntime about a microsecond whatever its arithmetic: the standardisation is
    folded into the linear layer (a ``clip`` becomes per-statistic bounds on the raw
    statistics: two element-wise operations), only the logits of the chosen tasks are
    kept, and the statistics are reduced along the time axis of the ``(batch, F, window)`` layout (the
    TCN's own: its transpose serves both), the mean and the sd by one layer-norm node.
    The whole window's recogniser is 9 graph operations, softmax included, 11 with a
    ``clip`` (13 with the explicit formula, 18 unfolded); ``benchmarks/task_free_latency/results.md``
    measures the step.

    Parameters
    ----------
    classifier : SummaryClassifier
        The fitted recogniser (left unchanged).
    columns : sequence of int or None, default=None
        The tasks (logit columns) to keep, in order; None keeps all.

    Examples
    --------
    >>> import torch
    >>> module = SummaryClassifier(3, 4)
    >>> _ = module.fit_scaling(torch.randn(50, 16, 3))
    >>> windows = torch.randn(5, 16, 3)
    >>> folded = FoldedSummaryClassifier(module, columns=[2, 0])
    >>> torch.allclose(folded(windows), module(windows)[:, [2, 0]], atol=1e-5)
    True
    """

    reads_windows = True

    def __init__(self, classifier, columns=None):
        super().__init__()
        n_stats = classifier.stat_mean.numel()
        weight = classifier.out.weight.detach().double()
        bias = classifier.out.bias.detach().double()
        if columns is not None:
            index = torch.as_tensor([int(c) for c in columns])
            weight, bias = weight[index], bias[index]
        # logits = W (s - mean) / scale + b  =  (W / scale) s + (b - (W / scale) mean)
        weight = weight / classifier.stat_scale.double()
        bias = bias - weight @ classifier.stat_mean.double()
        self.n_features = n_stats // 5
        self.length, self.span = classifier.length, classifier.span
        weight = weight.T  # (5 statistics x F, n_columns): summary_statistics' order
        mean, scale = classifier.stat_mean.double(), classifier.stat_scale.double()
        if self.length is None:  # one summary: _channel_statistics' order, (F x 5)
            weight = weight.reshape(5, self.n_features, -1).transpose(0, 1)
            mean, scale = (v.reshape(5, self.n_features).T.reshape(-1) for v in (mean, scale))
        self.register_buffer("weight", weight.reshape(n_stats, -1).float().contiguous())
        self.register_buffer("bias", bias.float())
        self.clip = classifier.clip
        if self.clip is not None:
            # |(s - mean) / scale| <= clip  <=>  mean - clip scale <= s <= mean + clip scale
            self.register_buffer("low", (mean - self.clip * scale).float())
            self.register_buffer("high", (mean + self.clip * scale).float())
        self.eps = 1e-6

    def forward(self, windows):
        """Task logits of the kept columns.

        Parameters
        ----------
        windows : Tensor of shape (batch, window, n_features)
            Scaled causal windows.

        Returns
        -------
        logits : Tensor of shape (batch, n_columns)
            Unnormalised log-probabilities of the kept tasks.
        """
        reads = windows.shape[1] if self.span is None else min(self.span, windows.shape[1])
        if self.length is None:
            # Transposed first, sliced after: the transpose is the TCN's own, shared.
            stats = _channel_statistics(windows.transpose(1, 2)[..., -reads:], self.eps)
            flat = stats.reshape(stats.shape[0], 5 * self.n_features)
        else:
            # Not the layer-norm form: on the gathered (batch, positions, length, F)
            # tensor its transpose made the ONNX step 2.4 times as slow.
            flat = summary_statistics(windows[:, -reads:], self.length)
        if self.clip is not None:
            flat = torch.maximum(torch.minimum(flat, self.high), self.low)
        # addmm: one Gemm in ONNX instead of MatMul and Add.
        return torch.addmm(self.bias, flat, self.weight)


__all__ = ["FeatureClassifier", "FoldedSummaryClassifier", "SummaryClassifier",
           "WindowClassifier"]
