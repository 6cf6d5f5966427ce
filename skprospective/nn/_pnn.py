"""Progressive columns (Rusu et al., 2016): one backbone column per task, lateral links.

Each task gets its own copy of the configured backbone (a *column*). Column ``k`` sees
the hidden states of every earlier column ``j < k`` through small trainable *lateral
adapters* that belong to column ``k``; the earlier columns are frozen by the strategy
(:class:`skprospective.strategies.PNN`), so learning task ``k`` cannot change what
tasks ``j < k`` compute. Two lateral designs:

- **TCN** (``lateral="blocks"``, the default for :class:`~skprospective.nn.TCNBackbone`
  columns): as in the paper's layer-wise scheme, block ``b >= 1`` of column ``k`` adds
  ``sum_j U_bj h_{b-1}^{(j)}`` (a 1x1 convolution, hence still causal) to the
  pre-activation of its first convolution, where ``h_{b-1}^{(j)}`` is the output of block
  ``b - 1`` of column ``j``; plus the feature-level links below.
- **any backbone** (``lateral="features"``): the column is a black box built by
  ``build()``; its feature vector becomes ``z_k + sum_j V_kj z_j`` with a linear
  ``V_kj``. Since the task head's first layer is linear, this is a lateral link into
  the head, Rusu's output-layer connection.

Heads stay outside the columns (in :class:`~skprospective.nn.MultiTaskNet`): task ``k``
has its own head, reading the features of its own column ``k``.
"""

import torch
from torch import nn

from ._tcn import TCNBackbone

#: The ``lateral=`` choices of :class:`ProgressiveColumns` (and of the PNN strategy).
LATERALS = ("auto", "blocks", "features")


class _Column(nn.Module):
    """One task's backbone copy and the lateral adapters into it from earlier columns."""

    def __init__(self, body, n_previous, blocks):
        super().__init__()
        self.body = body
        width = body.out_features
        # block_laterals[b - 1][j]: output of block b - 1 of column j -> block b of this one
        self.block_laterals = nn.ModuleList()
        if blocks and n_previous:
            for block in list(body.blocks)[1:]:
                channels = block.conv1.in_channels
                out = block.conv1.out_channels
                self.block_laterals.append(
                    nn.ModuleList(nn.Conv1d(channels, out, 1) for _ in range(n_previous))
                )
        self.feature_laterals = nn.ModuleList(
            nn.Linear(width, width) for _ in range(n_previous)
        )

    @property
    def frozen(self):
        return not any(p.requires_grad for p in self.parameters())


def _block(block, h, lateral):
    """A TCN ``TemporalBlock`` (:mod:`skprospective.nn`) with a lateral input added before
    the first activation (identical to ``block(h)`` when ``lateral`` is None)."""
    pre = block.conv1(h)
    if lateral is not None:
        pre = pre + lateral
    out = block.dropout(torch.relu(pre))
    out = block.dropout(torch.relu(block.conv2(out)))
    return torch.relu(out + block.skip(h))


class ProgressiveColumns(nn.Module):
    """Task-aware backbone of progressive columns: ``forward(windows, task)``.

    Starts with one column (the first task's, built when the module is made, so a
    one-task PNN is the plain backbone); :meth:`add_column` appends one for a new task
    with lateral adapters from all existing columns. Each sample's features are those
    of its task's column. Freezing old columns is the strategy's job
    (:meth:`freeze_except`); frozen columns stay in eval mode even in ``train()``.

    Parameters
    ----------
    build : callable
        ``build()`` returns a new backbone with ``out_features``; called once per column.
    lateral : {"auto", "blocks", "features"}, default="auto"
        ``"blocks"``: per-block lateral links, only for
        :class:`~skprospective.nn.TCNBackbone` columns; ``"features"``: links between
        the columns' feature vectors only (any backbone); ``"auto"``: ``"blocks"`` for a
        TCN, else ``"features"``.

    Attributes
    ----------
    columns : nn.ModuleList
        One column per task, in task order.
    out_features : int
    task_aware : bool
        Always True: :class:`~skprospective.nn.MultiTaskNet` passes each sample's task.

    Examples
    --------
    >>> import torch
    >>> from functools import partial
    >>> from skprospective.nn import TCNBackbone
    >>> net = ProgressiveColumns(partial(TCNBackbone, 3, 16, channels=8))
    >>> net.add_column(); net.add_column()
    >>> len(net.columns), net.lateral_mode
    (3, 'blocks')
    >>> net(torch.zeros(4, 16, 3), torch.tensor([0, 1, 2, 2])).shape
    torch.Size([4, 8])
    """

    task_aware = True

    def __init__(self, build, lateral="auto"):
        super().__init__()
        if lateral not in LATERALS:
            raise ValueError(f"lateral must be one of {LATERALS}, got {lateral!r}.")
        self.build = build
        first = build()
        is_tcn = isinstance(first, TCNBackbone)
        if lateral == "blocks" and not is_tcn:
            raise ValueError(
                "lateral='blocks' needs TCN columns (backbone='tcn'); "
                f"got {type(first).__name__}. Use lateral='features'."
            )
        self.lateral_mode = "blocks" if lateral == "auto" and is_tcn else (
            "features" if lateral == "auto" else lateral)
        self.out_features = first.out_features
        self.columns = nn.ModuleList([_Column(first, 0, self.lateral_mode == "blocks")])

    def add_column(self):
        """Append a column (for a new task) with laterals from every existing column."""
        self.columns.append(
            _Column(self.build(), len(self.columns), self.lateral_mode == "blocks")
        )

    def ensure_columns(self, n):
        """Add columns until there are ``n`` (no-op when there are already enough).

        Parameters
        ----------
        n : int
            The number of columns wanted (the number of tasks).
        """
        while len(self.columns) < n:
            self.add_column()

    def freeze_except(self, index):
        """Make column ``index`` trainable and every other column frozen.

        Parameters
        ----------
        index : int
            The column (task) to train.
        """
        for i, column in enumerate(self.columns):
            column.requires_grad_(i == index)
        self.train(self.training)

    def train(self, mode=True):
        """Set training mode, keeping frozen columns in eval mode.

        Parameters
        ----------
        mode : bool, default=True
            Training (True) or evaluation (False) mode for the trainable columns.

        Returns
        -------
        self : ProgressiveColumns
        """
        super().train(mode)
        for column in self.columns:
            if column.frozen:
                column.eval()
        return self

    def column_features(self, windows, n):
        """Feature vectors of the first ``n`` columns, with no data-dependent control flow.

        Column ``k``'s features are what :meth:`forward` gives a window of task ``k``;
        columns ``k + 1, ...`` never influence them. ``n`` is a Python int, so the
        computation has static shapes: this is the method exporters (``torch.export``,
        ONNX) trace, where :meth:`forward` must read the largest task index from its
        ``task`` tensor.

        Parameters
        ----------
        windows : Tensor of shape (batch, window, n_features)
            Causal windows, oldest row first.
        n : int
            How many columns (from the first) to run, ``1 <= n <= len(columns)``.

        Returns
        -------
        features : list of n Tensors of shape (batch, out_features)
            Element ``k``: the features of column ``k``.

        Examples
        --------
        >>> import torch
        >>> from functools import partial
        >>> from skprospective.nn import TCNBackbone
        >>> net = ProgressiveColumns(partial(TCNBackbone, 3, 16, channels=8))
        >>> net.add_column()
        >>> x = torch.zeros(4, 16, 3)
        >>> [f.shape for f in net.column_features(x, 2)]
        [torch.Size([4, 8]), torch.Size([4, 8])]
        >>> bool(torch.equal(net.column_features(x, 2)[1], net(x, torch.ones(4, dtype=torch.long))))
        True
        """
        n = int(n)
        if not 1 <= n <= len(self.columns):
            raise ValueError(f"n must be between 1 and {len(self.columns)} columns, got {n}.")
        return self._features(windows, n)

    def _features(self, x, n):
        """Feature vectors of the first ``n`` columns, each ``(batch, out_features)``."""
        columns = list(self.columns)[:n]
        if self.lateral_mode == "blocks":
            hidden = []  # hidden[j]: outputs of column j's blocks so far
            h = x.transpose(1, 2)
            tops = []
            for k, column in enumerate(columns):
                states = []
                inp = h
                for b, block in enumerate(column.body.blocks):
                    lateral = None
                    if b > 0 and k > 0:
                        adapters = column.block_laterals[b - 1]
                        lateral = sum(adapters[j](hidden[j][b - 1]) for j in range(k))
                    inp = _block(block, inp, lateral)
                    states.append(inp)
                hidden.append(states)
                tops.append(inp[:, :, -1])
        else:
            tops = [column.body(x) for column in columns]
        out = []
        for k, column in enumerate(columns):
            z = tops[k]
            if k > 0:
                z = z + sum(column.feature_laterals[j](tops[j]) for j in range(k))
            out.append(z)
        return out

    def forward(self, windows, task):
        """Features of each window from its own task's column.

        Parameters
        ----------
        windows : Tensor of shape (batch, window, n_features)
            Causal windows, oldest row first.
        task : Tensor of shape (batch,) of int
            Task index (column) of each window.

        Returns
        -------
        features : Tensor of shape (batch, out_features)
            One feature vector per window.
        """
        # Columns beyond the batch's largest task are not needed; under tracing the
        # shapes must not depend on values, so every column runs.
        if torch.jit.is_tracing() or task.numel() == 0:
            n = len(self.columns)
        else:
            n = int(task.max()) + 1
        feats = self._features(windows, n)
        if n == 1:
            return feats[0]
        return torch.stack(feats, dim=1)[torch.arange(windows.shape[0]), task]


__all__ = ["ProgressiveColumns"]
