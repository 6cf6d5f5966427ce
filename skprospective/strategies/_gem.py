"""Gradient episodic memory (Lopez-Paz & Ranzato, 2017) for regression with MSE."""

from numbers import Integral, Real

import numpy as np
import torch
from scipy.optimize import nnls
from sklearn.utils._param_validation import Interval

from ._base import Strategy, _originals


def project_gradient(g, G, margin=0.0):
    """GEM's projection: the gradient closest to ``g`` that no stored task's gradient opposes.

    Solves ``min ½‖g̃ − g‖²`` subject to ``⟨g̃, g_k⟩ ≥ 0`` for every row ``g_k`` of ``G``
    through its dual, ``min_{v ≥ margin} ½‖Gᵀv + g‖²``, which is a non-negative least
    squares problem (``scipy.optimize.nnls`` on ``Gᵀ``, shifted by ``margin``); then
    ``g̃ = g + Gᵀv``. The NNLS optimality conditions are exactly ``G g̃ ≥ 0``, so no
    ridge term is needed (the reference implementation adds one to the Gram matrix for
    its QP solver). With one row the closed form ``v = max(margin, −⟨g, g_1⟩/‖g_1‖²)``
    is used. ``margin > 0`` is the reference code's ``memory_strength``: a lower bound
    on the dual variables that pushes the update further into the feasible cone.

    Parameters
    ----------
    g : ndarray of shape (n_params,)
    G : ndarray of shape (n_tasks, n_params)
    margin : float, default=0.0

    Returns
    -------
    g_tilde : ndarray of shape (n_params,)

    Examples
    --------
    >>> import numpy as np
    >>> g = np.array([1.0, -1.0]); G = np.array([[0.0, 1.0]])
    >>> project_gradient(g, G)
    array([1., 0.])
    """
    g = np.asarray(g, dtype=np.float64)
    G = np.atleast_2d(np.asarray(G, dtype=np.float64))
    if len(G) == 1:
        norm2 = float(G[0] @ G[0])
        if norm2 == 0.0:
            return g.copy()
        v = max(margin, -float(G[0] @ g) / norm2)
        return g + v * G[0]
    shifted = g + margin * G.sum(axis=0)
    return g + G.T @ (_dual_nnls(G, shifted) + margin)


def _dual_nnls(G, h):
    """``argmin_{u ≥ 0} ½‖Gᵀu + h‖²``, solved in the K-dimensional space of the tasks.

    With the Gram matrix ``GGᵀ = LLᵀ`` the objective is ``½‖Lᵀu + L⁻¹Gh‖²`` up to a
    constant, so NNLS runs on a K × K system instead of ``n_params × K`` (the same
    minimiser, no ridge). If the Gram matrix is singular (two memories with parallel
    gradients) the original ``n_params × K`` problem is solved instead.
    """
    gram = G @ G.T
    try:
        L = np.linalg.cholesky(gram)
    except np.linalg.LinAlgError:
        return nnls(G.T, -h)[0]
    if np.diag(L).min() <= 1e-7 * np.sqrt(np.diag(gram).max()):
        return nnls(G.T, -h)[0]  # numerically singular: keep the exact formulation
    rhs = -np.linalg.solve(L, G @ h)
    return nnls(L.T, rhs)[0]


class GEM(Strategy):
    """Project each step's gradient so that no earlier task's memory loss goes up.

    The episodic memory of a task is the original samples conventional replay would
    rehearse (the task-balanced reservoir, same quota), but they are *not* added to
    the training batches (``trains_on_rehearsal = False``). After every backward pass
    on the new task's batch, the gradient ``g_k`` of the mean squared error on each
    earlier task's memory is computed (with ``torch.autograd.grad``, so the
    batch's ``.grad`` is left alone; by default on a random subset of ``memory_batch_size``
    samples per task); if any ``⟨g, g_k⟩ < 0`` the batch gradient is
    replaced by its GEM projection (:func:`project_gradient`), so that to first order
    the step does not increase any stored task's loss.

    In :meth:`~skprospective.TaskIncrementalRegressor.fit` (joint learning) every
    task's data is in the batches and nothing is projected.

    Parameters
    ----------
    memory_strength : float, default=0.5
        ``margin`` of :func:`project_gradient` (the reference implementation's and
        Avalanche's default); 0 is the minimal-norm projection of the paper.
    memory_batch_size : int or None, default=100
        How many of each earlier task's stored samples are drawn at random (without
        replacement, anew at every step) for its reference gradient ``g_k``; a memory
        of at most that size is used whole. The default makes each ``g_k`` an estimate
        of the same kind as the batch gradient it constrains (the estimator's default
        ``batch_size`` is also 100), so a step costs about ``1 + n_earlier_tasks``
        forward/backward passes of a batch, whatever the rehearsal budget. None uses the
        whole memory at every step, as in the original GEM (and Avalanche with
        ``patterns_per_exp`` = the quota): on the EPIC anchor of ``benchmarks/strategies``
        (about 600–1200 stored windows per task) that was 2.4× slower for the same
        accuracy (mean R² 0.955 with None, 0.956 with 100; SGD, seed 0).

    Attributes
    ----------
    memory_ : dict of int to (Tensor, Tensor)
        Episodic memory (windows, targets) of each task index.
    n_projected_, n_checked_ : int
        Steps whose gradient was projected, and steps with a reference gradient
        (diagnostics).

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import TaskIncrementalRegressor
    >>> rng = np.random.default_rng(0)
    >>> X = rng.normal(size=(200, 2)); y = X[:, 0]
    >>> est = TaskIncrementalRegressor(strategy=GEM(), rehearsal_size=40, window=4,
    ...                                max_epochs=1, random_state=0)
    >>> est = est.partial_fit(X[:100], y[:100], task="a").partial_fit(X[100:], y[100:], task="b")
    >>> {i: len(w) for i, (w, t) in est.strategy_.memory_.items()}
    {0: 20, 1: 20}
    """

    uses_rehearsal = True
    trains_on_rehearsal = False

    _parameter_constraints = {
        "memory_strength": [Interval(Real, 0, None, closed="left")],
        "memory_batch_size": [Interval(Integral, 1, None, closed="left"), None],
    }

    def __init__(self, memory_strength=0.5, memory_batch_size=100):
        self.memory_strength = memory_strength
        self.memory_batch_size = memory_batch_size

    def initialize(self):
        self.memory_ = {}  # task index -> (windows, targets)
        self._current = None
        self.n_projected_ = 0
        self.n_checked_ = 0
        return self

    def rehearsal(self, module, task_index, items, quota, generator):
        windows, targets = _originals(items, quota)
        self.memory_[task_index] = (windows, targets)
        return windows, targets

    def begin_task(self, module, task, generator):
        self._current = task.index

    def end_task(self, module, task, train, generator):
        self._current = None

    def reference_gradients(self, module, params, tasks):
        """Rows ``g_k``: gradient of the MSE on each task's memory, flattened like ``params``.

        Parameters
        ----------
        module : skprospective.nn.MultiTaskNet
            The network being trained.
        params : list of torch.nn.Parameter
            The parameters whose gradient is constrained, in a fixed order.
        tasks : iterable of int
            Indices of the stored tasks.

        Returns
        -------
        G : Tensor of shape (len(tasks), n_parameters)
            One flattened reference gradient per task (zeros for unused parameters).
        """
        rows = []
        with torch.enable_grad():
            for k in tasks:
                windows, targets = self.memory_[k]
                if self.memory_batch_size is not None and self.memory_batch_size < len(windows):
                    pick = torch.randperm(len(windows))[: self.memory_batch_size]
                    windows, targets = windows[pick], targets[pick]
                index = torch.full((len(windows),), k, dtype=torch.long)
                loss = torch.nn.functional.mse_loss(module(windows, index), targets)
                grads = torch.autograd.grad(loss, params, allow_unused=True)
                rows.append(_flat(grads, params))
        return torch.stack(rows)

    def on_gradients(self, module):
        if self._current is None:
            return
        tasks = [k for k in sorted(self.memory_)
                 if k != self._current and len(self.memory_[k][0])]
        if not tasks:
            return
        params = [p for p in module.parameters() if p.requires_grad]
        g = _flat([p.grad for p in params], params)
        G = self.reference_gradients(module, params, tasks)
        self.n_checked_ += 1
        if bool((G @ g >= 0).all()):
            return
        self.n_projected_ += 1
        g_new = torch.as_tensor(
            project_gradient(g.double().numpy(), G.double().numpy(), self.memory_strength),
            dtype=g.dtype,
        )
        offset = 0
        for p in params:
            n = p.numel()
            chunk = g_new[offset : offset + n].view_as(p)
            if p.grad is None:
                p.grad = chunk.clone()
            else:
                p.grad.copy_(chunk)
            offset += n

    def state_dict(self):
        return {str(k): list(v) for k, v in self.memory_.items()}

    def load_state_dict(self, state, module):
        self.memory_ = {int(k): tuple(v) for k, v in state.items()}


def _flat(grads, params):
    return torch.cat([
        (torch.zeros_like(p) if g is None else g.detach()).reshape(-1)
        for g, p in zip(grads, params)
    ])
