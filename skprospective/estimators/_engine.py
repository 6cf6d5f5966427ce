"""The one training loop of the project: a skorch net built for each training run.

Strategies plug into it through three hooks (an extra loss term, a gradient
adjustment after backward, and a hook after each optimiser step); everything
else (batching, early stopping, progress, user callbacks) is skorch's.
"""

import math

import torch
from skorch import NeuralNet
from skorch.callbacks import Callback, EarlyStopping, LRScheduler, ProgressBar
from skorch.dataset import Dataset
from skorch.helper import predefined_split
from torch import nn


class TrainingDivergedError(RuntimeError):
    """The training loss became NaN or infinite; the estimator is left as it was.

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import TaskIncrementalRegressor, TrainingDivergedError
    >>> X = np.random.default_rng(0).normal(size=(200, 2)); y = 1e30 * X[:, 0]
    >>> est = TaskIncrementalRegressor(window=4, max_epochs=2, lr=1e3, random_state=0)
    >>> try:
    ...     est.fit(X, y)
    ... except TrainingDivergedError:
    ...     print("diverged; fitted:", hasattr(est, "module_"))
    diverged; fitted: False
    """


class TensorBatches:
    """Mini-batches sliced straight from in-memory tensors.

    skorch's default DataLoader collates sample by sample, which dominates the
    step time of the small networks used here.
    """

    def __init__(self, dataset, batch_size, shuffle=False):
        self.X, self.y = dataset.X, dataset.y
        self.n = len(dataset)
        self.batch_size = batch_size
        self.shuffle = shuffle

    def __len__(self):
        return math.ceil(self.n / self.batch_size)

    def __iter__(self):
        order = torch.randperm(self.n) if self.shuffle else None
        for start in range(0, self.n, self.batch_size):
            if order is None:
                rows = slice(start, start + self.batch_size)
            else:
                rows = order[start : start + self.batch_size]
            yield {k: v[rows] for k, v in self.X.items()}, self.y[rows]


class StrategyHooks(Callback):
    """Calls a strategy's gradient and step hooks, and refuses non-finite losses."""

    def __init__(self, strategy=None, describe=""):
        self.strategy = strategy
        self.describe = describe

    def on_grad_computed(self, net, named_parameters, **kwargs):
        if self.strategy is not None:
            self.strategy.on_gradients(net.module_)

    def on_epoch_end(self, net, **kwargs):
        if self.strategy is not None:
            self.strategy.on_epoch_end(net.module_, net.history[-1, "epoch"])

    def on_batch_end(self, net, batch=None, training=None, **kwargs):
        if not training:
            return
        loss = kwargs["loss"]
        if not torch.isfinite(loss):
            raise TrainingDivergedError(
                f"The training loss became {loss.item()} at epoch {len(net.history)} "
                f"{self.describe}. The optimiser diverged: lower `lr` (now {net.lr}), "
                "or check the inputs for extreme values; for regularisation strategies, "
                "a smaller penalty weight (e.g. `strategy__ewc_lambda`) also helps."
            )
        if self.strategy is not None:
            self.strategy.on_step(net.module_)


class _TrainingNet(NeuralNet):
    """skorch NeuralNet whose loss gets the strategy's penalty while training."""

    def __init__(self, *args, penalty=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.penalty = penalty

    def get_loss(self, y_pred, y_true, X=None, training=False):
        loss = super().get_loss(y_pred, y_true, X=X, training=training)
        if training and self.penalty is not None:
            extra = self.penalty(self.module_)
            if extra is not None:
                loss = loss + extra
        return loss


OPTIMIZERS = {"adam": torch.optim.Adam, "sgd": torch.optim.SGD}

#: Learning-rate schedules of a training run (each run, i.e. each task, starts at ``lr``).
LR_SCHEDULES = ("constant", "cosine", "plateau")


def _lr_scheduler(schedule, epochs, patience, monitor):
    """The skorch callback of ``schedule`` over a run of ``epochs`` epochs, or None."""
    if schedule == "constant":
        return None
    if schedule == "cosine":
        # Anneals to 0 over the whole epoch budget; early stopping may end the run sooner.
        return LRScheduler(policy=torch.optim.lr_scheduler.CosineAnnealingLR,
                           T_max=max(epochs, 1))
    if schedule == "plateau":
        # Halves the rate after half the early-stopping patience without improvement,
        # so a run gets at least one smaller step before it is stopped.
        return LRScheduler(policy=torch.optim.lr_scheduler.ReduceLROnPlateau,
                           monitor=monitor, factor=0.5, patience=max(patience // 2, 1))
    raise ValueError(f"Unknown lr_schedule {schedule!r}; expected one of {LR_SCHEDULES}.")


class _EarlyStopping(EarlyStopping):
    """skorch's early stopping that never stops before ``min_epochs`` epochs have run.

    The best epoch is tracked from the first epoch on; the patience only counts once the
    minimum budget is spent, so a short task still gets its ``min_steps`` updates.
    """

    def __init__(self, *args, min_epochs=0, **kwargs):
        super().__init__(*args, **kwargs)
        self.min_epochs = min_epochs

    def on_epoch_end(self, net, **kwargs):
        if len(net.history) >= self.min_epochs:
            return super().on_epoch_end(net, **kwargs)
        patience = self.patience
        self.patience = float("inf")  # within the minimum budget: track the best, never stop
        try:
            super().on_epoch_end(net, **kwargs)
        finally:
            self.patience = patience
            self.misses_ = min(self.misses_, patience - 1)


def _silent(*args, **kwargs):
    pass


def train_module(
    module,
    X,
    y,
    *,
    valid=None,
    optimizer="adam",
    lr=1e-3,
    momentum=0.9,
    weight_decay=0.0,
    batch_size=100,
    max_epochs=10,
    patience=10,
    min_steps=0,
    lr_schedule="constant",
    strategy=None,
    callbacks=None,
    verbose=0,
    describe="",
    criterion=nn.MSELoss,
    criterion_params=None,
):
    """Train ``module`` in place on tensors with the project's skorch loop.

    Parameters
    ----------
    module : nn.Module
        Its ``forward`` takes the keys of ``X`` as keyword arguments.
    X : dict of str to Tensor
    y : Tensor
    valid : tuple (X_valid, y_valid), default=None
        Data for early stopping; without it, early stopping watches the training loss.
    optimizer : {"adam", "sgd"}
    min_steps : int, default=0
        At least this many optimiser steps: the run lasts at least
        ``ceil(min_steps / batches per epoch)`` epochs (more than ``max_epochs`` for a
        short task) and early stopping does not stop it before.
    lr_schedule : {"constant", "cosine", "plateau"}, default="constant"
        ``"cosine"`` anneals the rate from ``lr`` to 0 over the run's epoch budget;
        ``"plateau"`` halves it after ``patience // 2`` epochs without improvement of the
        monitored loss. The chosen rate is recorded in the history as ``event_lr``.
    strategy : Strategy, default=None
        Supplies the penalty, gradient and step hooks.
    callbacks : list of skorch callbacks or (name, callback) pairs, default=None
    describe : str
        Where this run is in the bigger picture, for error messages.
    criterion : torch loss class, default=nn.MSELoss
        The loss (a mode recogniser trains with ``nn.CrossEntropyLoss``).
    criterion_params : dict, default=None
        Keyword arguments of the loss (e.g. class ``weight``).

    Returns
    -------
    history : skorch.history.History
    """
    optimizer_kwargs = {"optimizer__weight_decay": weight_decay}
    if optimizer == "sgd":
        optimizer_kwargs["optimizer__momentum"] = momentum
    monitor = "valid_loss" if valid is not None else "train_loss"
    n_batches = math.ceil(len(y) / batch_size)
    min_epochs = math.ceil(min_steps / max(n_batches, 1))
    epochs = max(max_epochs, min_epochs)
    scheduler = _lr_scheduler(lr_schedule, epochs, patience, monitor)
    run_callbacks = [
        ("strategy_hooks", StrategyHooks(strategy, describe)),
        # Before early stopping, which ends the run from its on_epoch_end: so the last
        # epoch's rate is recorded too.
        *([("lr_schedule", scheduler)] if scheduler is not None else []),
        (
            "early_stopping",
            _EarlyStopping(
                monitor=monitor, patience=patience, load_best=True,
                sink=print if verbose else _silent, min_epochs=min_epochs,
            ),
        ),
    ]
    if verbose >= 2:
        run_callbacks.append(("progress_bar", ProgressBar()))
    for i, cb in enumerate(callbacks or []):
        run_callbacks.append(cb if isinstance(cb, tuple) else (f"user_{i}", cb))
    net = _TrainingNet(
        module=module,
        criterion=criterion,
        optimizer=OPTIMIZERS[optimizer],
        lr=lr,
        batch_size=batch_size,
        max_epochs=epochs,
        train_split=predefined_split(Dataset(*valid)) if valid is not None else None,
        iterator_train=TensorBatches,
        iterator_train__shuffle=True,
        iterator_valid=TensorBatches,
        callbacks=run_callbacks,
        verbose=int(verbose),
        device="cpu",
        penalty=None if strategy is None else strategy.penalty,
        **optimizer_kwargs,
        **{f"criterion__{k}": v for k, v in (criterion_params or {}).items()},
    )
    net.fit(X, y)
    stopper = dict(net.callbacks_)["early_stopping"]
    # The same condition as skorch's EarlyStopping.on_train_end, which just restored them.
    if (strategy is not None and stopper.best_model_weights_ is not None
            and stopper.best_epoch_ != net.history[-1, "epoch"]):
        strategy.on_weights_restored(module, stopper.best_epoch_)
    module.eval()
    return net.history
