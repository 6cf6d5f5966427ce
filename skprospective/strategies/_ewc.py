"""Elastic weight consolidation (Kirkpatrick et al., 2017) for regression with MSE."""

import warnings
from numbers import Integral, Real

import torch
from sklearn.utils._param_validation import Interval
from torch.func import functional_call, grad, vmap

from ._base import Strategy, quadratic_penalty


def per_sample_fisher(module, windows, targets, task_index, batch_size=256):
    """Diagonal empirical Fisher of a Gaussian likelihood, from per-sample gradients.

    For each sample ``n`` the gradient ``g_n = ∇θ ½‖y_n − f(x_n)‖²`` is the score of a
    unit-variance Gaussian likelihood ``N(y_n; f(x_n), I)`` (targets are standardised
    inside the estimator, so unit variance is their scale); the Fisher is the mean of
    ``g_n ** 2`` over the samples. Per-sample gradients come from ``torch.func.vmap``,
    so the result does not depend on a mini-batch size (the *mini-batch* empirical
    Fisher, squares of batch-mean gradients, shrinks roughly with the batch size).

    Parameters
    ----------
    module : MultiTaskNet
    windows : Tensor of shape (n, window, n_features)
    targets : Tensor of shape (n, n_outputs)
    task_index : int
    batch_size : int, default=256
        Samples per vectorised chunk (memory, not the result).

    Returns
    -------
    fisher : dict of str to Tensor
        One tensor per trainable parameter, same shape as the parameter.

    Examples
    --------
    >>> import torch
    >>> from skprospective.nn import MultiTaskNet, TCNBackbone
    >>> net = MultiTaskNet(TCNBackbone(2, 8, channels=4), n_outputs=1); net.add_task()
    >>> F = per_sample_fisher(net, torch.randn(10, 8, 2), torch.randn(10, 1), 0)
    >>> bool(all((f >= 0).all() for f in F.values()))
    True
    """
    names = [n for n, p in module.named_parameters() if p.requires_grad]
    params = {n: p.detach() for n, p in module.named_parameters() if p.requires_grad}

    def loss(p, window, target, task):
        out = functional_call(module, p, (window[None], task[None]))
        return 0.5 * ((out - target[None]) ** 2).sum()

    per_sample = vmap(grad(loss), in_dims=(None, 0, 0, 0))
    fisher = {n: torch.zeros_like(params[n]) for n in names}
    tasks = torch.full((len(windows),), task_index, dtype=torch.long)
    with torch.enable_grad(), warnings.catch_warnings():
        # Backbones without a vmap batching rule (LSTM, attention) fall back to a slow
        # but correct loop; torch says so on every call.
        warnings.filterwarnings("ignore", message="There is a performance drop")
        for start in range(0, len(windows), batch_size):
            rows = slice(start, start + batch_size)
            grads = per_sample(params, windows[rows], targets[rows], tasks[rows])
            for n in names:
                fisher[n] += (grads[n] ** 2).sum(0)
    return {n: f / max(len(windows), 1) for n, f in fisher.items()}


class EWC(Strategy):
    """Quadratic penalty on moving parameters that mattered for earlier tasks.

    After each task the diagonal empirical Fisher ``F_t`` of the task's training windows
    is computed from per-sample gradients of the squared error (Gaussian likelihood,
    see :func:`per_sample_fisher`). Tasks are accumulated *online* (Schwarz et al.,
    2018; Huszár, 2018): ``F <- decay * F + F_t`` and the anchor ``θ*`` is the
    parameters after the latest task, so memory does not grow with the number of tasks
    (``decay=1`` sums the Fishers). While a later task is learned the loss gets

    ``λ/2 · Σ_i F_i (θ_i − θ*_i)²``,

    which is zero at the anchor and grows quadratically away from it. Parameters that
    did not exist yet (a new task's head) are not penalised.

    A Laplace reading of the penalty: with the estimator's loss (mean squared error over
    the new task's ``N_new`` samples and ``O`` outputs) the Gaussian approximation of the
    old task's posterior from ``N_old`` samples corresponds to ``λ = 2 N_old / (O N_new)``,
    about 2 for one output and tasks of equal size. The default ``ewc_lambda=2`` is that
    value (not tuned); larger values trade plasticity for memory.

    Parameters
    ----------
    ewc_lambda : float, default=2.0
        Weight λ of the penalty.
    decay : float, default=1.0
        Factor applied to the accumulated Fisher before adding a new task's (online
        EWC's γ); 1 keeps every task's importance.
    fisher_samples : int or None, default=None
        Use at most this many of the task's training windows (drawn at random) for the
        Fisher; None uses all.
    fisher_batch_size : int, default=256
        Chunk size of the vectorised per-sample gradients (memory only).

    Attributes
    ----------
    fisher_ : dict of str to Tensor
        Accumulated diagonal Fisher per parameter name.
    anchor_ : dict of str to Tensor
        Parameters after the latest task (the penalty's centre).

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import TaskIncrementalRegressor
    >>> rng = np.random.default_rng(0)
    >>> X = rng.normal(size=(200, 2)); y = X[:, 0]
    >>> est = TaskIncrementalRegressor(strategy=EWC(ewc_lambda=10), window=4, max_epochs=1,
    ...                                random_state=0)
    >>> est = est.partial_fit(X[:100], y[:100], task="a")
    >>> est.strategy_.penalty(est.module_).detach().item()  # zero at the anchor
    0.0
    """

    _parameter_constraints = {
        "ewc_lambda": [Interval(Real, 0, None, closed="left")],
        "decay": [Interval(Real, 0, 1, closed="both")],
        "fisher_samples": [Interval(Integral, 1, None, closed="left"), None],
        "fisher_batch_size": [Interval(Integral, 1, None, closed="left")],
    }

    def __init__(self, ewc_lambda=2.0, decay=1.0, fisher_samples=None, fisher_batch_size=256):
        self.ewc_lambda = ewc_lambda
        self.decay = decay
        self.fisher_samples = fisher_samples
        self.fisher_batch_size = fisher_batch_size

    @classmethod
    def _get_test_params(cls, parameter_set="default"):
        return {"ewc_lambda": 10.0}

    def initialize(self):
        self.fisher_ = {}
        self.anchor_ = {}
        return self

    def end_task(self, module, task, train, generator):
        windows, targets = task.windows, task.targets
        if self.fisher_samples is not None and self.fisher_samples < len(windows):
            rows = torch.as_tensor(
                generator.choice(len(windows), self.fisher_samples, replace=False)
            )
            windows, targets = windows[rows], targets[rows]
        new = per_sample_fisher(module, windows, targets, task.index, self.fisher_batch_size)
        for name, f in new.items():
            old = self.fisher_.get(name)
            self.fisher_[name] = f if old is None else self.decay * old + f
        self.anchor_ = {
            name: p.detach().clone() for name, p in module.named_parameters()
            if name in self.fisher_
        }

    def penalty(self, module):
        if not self.fisher_ or self.ewc_lambda == 0:
            return None
        return 0.5 * self.ewc_lambda * quadratic_penalty(module, self.fisher_, self.anchor_)

    def state_dict(self):
        return {"fisher": dict(self.fisher_), "anchor": dict(self.anchor_)}

    def load_state_dict(self, state, module):
        self.fisher_ = dict(state.get("fisher", {}))
        self.anchor_ = dict(state.get("anchor", {}))
