"""Synaptic intelligence (Zenke et al., 2017): importance from the loss's path integral."""

from numbers import Real

import torch
from sklearn.utils._param_validation import Interval

from ._base import Strategy, quadratic_penalty


class SI(Strategy):
    """Quadratic penalty weighted by each parameter's contribution to the loss decrease.

    While task ``t`` is learned, every optimiser step adds ``−g_i · Δθ_i`` to a running
    path integral ``ω_i``, with ``g`` the gradient of the *task* loss (the gradient of the
    penalty, ``2 c Ω (θ − θ*)``, is subtracted from ``.grad`` exactly, as in the authors'
    code, which uses the unregularised gradient) and ``Δθ`` the step the optimiser took
    (:meth:`~Strategy.on_gradients` records ``g`` and ``θ`` before the step, :meth:`~Strategy.on_step`
    reads ``θ`` after it). At the end of the task

    ``Ω_i <- Ω_i + max(ω_i, 0) / (Δ_i² + ξ)``,

    with ``Δ_i`` the parameter's total change over the task and ``ξ`` the damping; ``ω``
    is reset and the anchor ``θ*`` becomes the current parameters. When early stopping
    restores the best epoch's weights, ``ω`` goes back to its value at the end of that
    epoch (:meth:`~Strategy.on_weights_restored`), so the path integral covers exactly the steps
    that led to the kept parameters. Negative path
    integrals (parameters whose steps increased the loss, through SGD noise or
    momentum) are clipped at 0 so that the penalty

    ``c · Σ_i Ω_i (θ_i − θ*_i)²``

    is a proper quadratic: zero at the anchor and growing away from it.

    Parameters
    ----------
    si_lambda : float, default=1.0
        Weight ``c`` of the penalty.
    xi : float, default=0.1
        Damping ``ξ`` of the importance for parameters that hardly moved.

    Attributes
    ----------
    omega_ : dict of str to Tensor
        Accumulated importance ``Ω`` per parameter name.
    anchor_ : dict of str to Tensor
        Parameters after the latest task.

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import TaskIncrementalRegressor
    >>> rng = np.random.default_rng(0)
    >>> X = rng.normal(size=(200, 2)); y = X[:, 0]
    >>> est = TaskIncrementalRegressor(strategy=SI(), window=4, max_epochs=2, random_state=0)
    >>> est = est.partial_fit(X[:100], y[:100], task="a")
    >>> bool(min(float(o.min()) for o in est.strategy_.omega_.values()) >= 0)
    True
    """

    _parameter_constraints = {
        "si_lambda": [Interval(Real, 0, None, closed="left")],
        "xi": [Interval(Real, 0, None, closed="neither")],
    }

    def __init__(self, si_lambda=1.0, xi=0.1):
        self.si_lambda = si_lambda
        self.xi = xi

    def initialize(self):
        self.omega_ = {}  # accumulated importance Ω
        self.anchor_ = {}  # θ* after the latest task
        self._path = {}  # running ω of the current task
        self._start = None  # θ when the current task began
        self._before = {}  # θ and task-loss gradient before the current step
        self._epoch_paths = {}  # ω at the end of each epoch of the current run
        return self

    @staticmethod
    def _trainable(module):
        return [(n, p) for n, p in module.named_parameters() if p.requires_grad]

    def begin_task(self, module, task, generator):
        self._start = {n: p.detach().clone() for n, p in self._trainable(module)}
        self._path = {}

    def penalty(self, module):
        if not self.omega_ or self.si_lambda == 0:
            return None
        return self.si_lambda * quadratic_penalty(module, self.omega_, self.anchor_)

    def on_gradients(self, module):
        if self._start is None:  # joint fit: no begin_task, the path starts here
            self._start = {n: p.detach().clone() for n, p in self._trainable(module)}
        self._before = {}
        for name, p in self._trainable(module):
            g = torch.zeros_like(p) if p.grad is None else p.grad.detach().clone()
            w = self.omega_.get(name)
            if w is not None and self.si_lambda:
                g -= 2 * self.si_lambda * w * (p.detach() - self.anchor_[name])
            self._before[name] = (p.detach().clone(), g)

    def on_step(self, module):
        for name, p in self._trainable(module):
            if name not in self._before:
                continue
            theta, g = self._before[name]
            contribution = -g * (p.detach() - theta)
            path = self._path.get(name)
            self._path[name] = contribution if path is None else path + contribution
        self._before = {}

    def on_epoch_end(self, module, epoch):
        if epoch == 1:  # a new training run
            self._epoch_paths = {}
        self._epoch_paths[epoch] = {n: w.clone() for n, w in self._path.items()}

    def on_weights_restored(self, module, epoch):
        self._path = self._epoch_paths[epoch]
        self._epoch_paths = {}

    def end_task(self, module, task, train, generator):
        if self._start is None:
            self._start = {}
        for name, p in module.named_parameters():
            path = self._path.get(name)
            if path is None:
                continue
            start = self._start.get(name, torch.zeros_like(p))
            delta = p.detach() - start
            importance = path.clamp(min=0) / (delta**2 + self.xi)
            old = self.omega_.get(name)
            self.omega_[name] = importance if old is None else old + importance
        self.anchor_ = {
            n: p.detach().clone() for n, p in module.named_parameters() if n in self.omega_
        }
        self._path = {}
        self._epoch_paths = {}
        self._start = None

    def state_dict(self):
        return {"omega": dict(self.omega_), "anchor": dict(self.anchor_)}

    def load_state_dict(self, state, module):
        self.omega_ = dict(state.get("omega", {}))
        self.anchor_ = dict(state.get("anchor", {}))
