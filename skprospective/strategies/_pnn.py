"""Progressive neural networks (Rusu et al., 2016): a frozen column per learned task."""

import warnings

from sklearn.utils._param_validation import StrOptions

from ..nn import LATERALS, ProgressiveColumns
from ._base import Strategy


class PNN(Strategy):
    """One backbone column per task, old columns frozen, lateral links from old to new.

    The estimator's configured backbone becomes the first column; each new task adds a
    fresh column (built the same way) with lateral adapters from every earlier column
    (see :class:`skprospective.nn.ProgressiveColumns` for the two lateral designs). Before task ``t`` is
    learned, every column but ``t``'s and every head but ``t``'s are frozen
    (``requires_grad_(False)``), so the parameters that earlier tasks use are
    bit-identical afterwards: a PNN cannot forget, and needs no rehearsal. Each task
    keeps its own head on its own column's features.

    Consequences worth knowing:

    - The network grows: column ``k`` costs one backbone plus ``k`` sets of adapters,
      and predicting task ``k`` runs columns ``0..k``.
    - Learning a *seen* task again trains only its own column and head; later columns
      read that column through their laterals, so later tasks can drift.
    - With ``head="shared"`` the single head stays trainable (it serves every task), so
      old tasks can drift through it; a ``UserWarning`` says so from the second task on.
    - :meth:`~skprospective.TaskIncrementalRegressor.fit` (joint learning) builds one
      column per task and trains all of them together.

    Parameters
    ----------
    lateral : {"auto", "blocks", "features"}, default="auto"
        ``"auto"``: per-block laterals for a TCN backbone, feature-level laterals for
        any other backbone.

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import TaskIncrementalRegressor
    >>> rng = np.random.default_rng(0)
    >>> X = rng.normal(size=(200, 2)); y = X[:, 0]
    >>> est = TaskIncrementalRegressor(strategy=PNN(), window=4, max_epochs=1, random_state=0)
    >>> est = est.partial_fit(X[:100], y[:100], task="a").partial_fit(X[100:], y[100:], task="b")
    >>> len(est.module_.backbone.columns)
    2
    """

    _parameter_constraints = {"lateral": [StrOptions(set(LATERALS))]}

    def __init__(self, lateral="auto"):
        self.lateral = lateral

    def make_backbone(self, build):
        return ProgressiveColumns(build, lateral=self.lateral)

    def add_task(self, module, index):
        module.backbone.ensure_columns(index + 1)

    def begin_task(self, module, task, generator):
        module.backbone.freeze_except(task.index)
        if module.shared_head and task.index > 0:
            warnings.warn(
                "strategy='pnn' with head='shared': the shared head keeps training, so "
                "earlier tasks can forget through it; head='task' keeps them frozen.",
                UserWarning, stacklevel=2,
            )
        if not module.shared_head:
            for i, head in enumerate(module.heads):
                head.requires_grad_(i == task.index)
