"""TaskIncrementalRegressor: a multitask network learned one locomotion task at a time."""

import copy
import warnings
from functools import partial
from numbers import Integral, Real

import numpy as np
import torch
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils import TransformerTags, check_random_state
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from ..metrics import r2
from ..nn import MultiTaskNet
from ..nn.backbones import BACKBONES, make_backbone
from ..preprocessing import causal_window_indices
from ..rehearsal import EXTRA_FIELDS, RehearsalItems, TaskBalancedReservoir, rehearsal_paths
from ..strategies import STRATEGIES, TaskData, make_strategy
from ._engine import OPTIMIZERS, train_module
from ._persistence import to_tensor
from ._validation import (
    check_sequence,
    ordered_unique,
    runs,
    split_sizes,
    task_array,
)

_PREDICT_BATCH = 4096
_SCALING = ("x_mean_", "x_scale_", "y_mean_", "y_scale_")


class TaskIncrementalRegressor(RegressorMixin, BaseEstimator):
    """Joint-angle regressor that learns locomotion tasks one after another.

    The model is ``f = f_t o f_s``: a shared backbone ``f_s`` over a causal window
    of sensor samples and a small head ``f_t`` per task (Dey et al., TMLR 2025).
    :meth:`partial_fit` learns one task at a time (task-incremental learning,
    Algorithm 1 of the paper): the task's samples are split in time order into a
    training part and a validation part, a head is added for a new task, the
    network is trained on the task's training windows plus the rehearsal samples
    of the earlier tasks, the strategy's end-of-task step runs (for prospective
    rehearsal: fitting the dynamics model ``g_t``), and the rehearsal samples of
    every seen task are rebuilt with the current network. :meth:`fit` learns all
    tasks jointly (multitask learning with validation-set rehearsal).

    Inputs and targets are standardised inside the estimator with the mean and
    standard deviation of the first training data it sees (the first task's
    training part for :meth:`partial_fit`, all training parts for :meth:`fit`);
    these statistics stay fixed afterwards so that old heads keep their meaning.

    Parameters
    ----------
    backbone : {"tcn", "lstm", "transformer", "mlp", "linear"}, default="tcn"
        Shared backbone ``f_s``.
    backbone_params : dict, default=None
        Keyword arguments of the backbone (e.g. ``{"channels": 32, "n_blocks": 3}``).
    head : {"task", "shared"}, default="task"
        One head per task, or a single head shared by all tasks (ablation).
    head_hidden : int, default=32
        Hidden width of each two-layer head.
    strategy : {"none", "replay", "prospective", "ewc", "si", "gem", "pnn", "noise", \
"matched_noise"}, default="replay"
        Continual-learning strategy (see :mod:`skprospective.strategies` and
        ``docs/strategies.md``).
    strategy_params : dict, default=None
        Hyper-parameters of the strategy, e.g. ``{"dynamics_epochs": 30}`` for
        ``"prospective"`` or ``{"ewc_lambda": 10.0}`` for ``"ewc"``.
    window : int, default=32
        Length of the causal window of sensor samples.
    rehearsal_size : int, default=3000
        Maximum number of rehearsal samples over all tasks (the paper's 3k),
        shared equally between tasks.
    validation_fraction : float, default=0.2
        Final share of each task's samples (in time order) used for validation
        (early stopping) and, by default, as the pool of rehearsal time steps.
    rehearsal_pool : {"validation", "all"}, default="validation"
        Which time steps of a task the reservoir samples from: the validation part
        (Algorithm 1 of the paper) or all of the task's samples (as experience
        replay usually does). On the EPIC anchor experiment (5 speeds, Adam) replay
        ended at mean/worst R² 0.970/0.933 with ``"validation"`` and 0.976/0.963 with
        ``"all"`` (``benchmarks/strategies/README.md``).
    fit_mode : {"joint", "sequential"}, default="joint"
        What :meth:`fit` does with several tasks. ``"joint"``: learn them together
        (multitask learning; no strategy has anything to protect, so EWC/SI penalties
        and GEM's projection never act). ``"sequential"``: learn them one after
        another in order of first appearance, exactly as :meth:`partial_fit` on an
        unfitted estimator, so that ``GridSearchCV``/``cross_validate`` over
        ``strategy_params`` tune and score the continual-learning behaviour (see
        :func:`skprospective.evaluation.task_holdout_split` for a matching ``cv``).
    batch_size : int, default=100
    max_epochs : int, default=30
        Epochs per task (per training round for :meth:`fit`).
    optimizer : {"adam", "sgd"}, default="adam"
        ``"sgd"`` with ``lr=1e-4``, ``momentum=0.9`` and ``batch_size=100`` is the
        paper's setting. Adam with ``lr=1e-3`` is the default because on the EPIC
        treadmill data (5 speeds in sequence) it ended within 0.014 R² of a per-task
        Ridge on every speed within 30 epochs per task, where the paper's SGD setting
        with the same budget fell 0.114 short (``benchmarks/core/epic_floor.md``).
        Targets are standardised, so SGD's effective step is ``1 / y_scale_**2`` of
        the same ``lr`` on a loss in degrees².
    lr : float, default=1e-3
    momentum : float, default=0.9
        Only used by ``"sgd"``.
    weight_decay : float, default=0.0
    patience : int, default=10
        Early-stopping patience in epochs on the validation loss.
    callbacks : list of skorch callbacks, default=None
        Passed to every skorch training run (one per task and round).
    random_state : int, RandomState instance or None, default=None
        Seeds weight initialisation, batch order and reservoir sampling.
    verbose : int, default=0
        1 prints skorch's epoch table, 2 adds a progress bar.

    Attributes
    ----------
    tasks_ : list
        Task labels in the order they were first seen.
    n_features_in_ : int
    feature_names_in_ : ndarray of str
        Only when ``X`` had string column names.
    n_outputs_ : int
    module_ : MultiTaskNet
        The fitted torch network (backbone and heads).
    strategy_ : Strategy
        The fitted strategy (for ``"prospective"`` it holds the dynamics models).
    buffer_ : TaskBalancedReservoir or None
        Kept validation time steps of every task (scaled), None without rehearsal.
    rehearsal_samples_ : dict
        Task label -> (windows, targets) rehearsed when the next task is learned.
    history_ : list of skorch History
        One per training run.
    x_mean_, x_scale_, y_mean_, y_scale_ : ndarray
        Standardisation statistics.

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import TaskIncrementalRegressor
    >>> t = np.arange(600) / 100
    >>> X = np.c_[np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)]
    >>> y = np.sin(2 * np.pi * t + 0.5)
    >>> est = TaskIncrementalRegressor(window=8, max_epochs=3, random_state=0)
    >>> est = est.partial_fit(X[:300], y[:300], task="slow")
    >>> est = est.partial_fit(X[300:], y[300:], task="fast")
    >>> est.tasks_
    ['slow', 'fast']
    >>> est.predict(X[:5], task="slow").shape
    (5,)
    """

    _parameter_constraints = {
        "backbone": [StrOptions(set(BACKBONES))],
        "backbone_params": [dict, None],
        "head": [StrOptions({"task", "shared"})],
        "head_hidden": [Interval(Integral, 1, None, closed="left")],
        "strategy": [StrOptions(set(STRATEGIES))],
        "strategy_params": [dict, None],
        "window": [Interval(Integral, 1, None, closed="left")],
        "rehearsal_size": [Interval(Integral, 0, None, closed="left")],
        "validation_fraction": [Interval(Real, 0, 1, closed="neither")],
        "rehearsal_pool": [StrOptions({"validation", "all"})],
        "fit_mode": [StrOptions({"joint", "sequential"})],
        "batch_size": [Interval(Integral, 1, None, closed="left")],
        "max_epochs": [Interval(Integral, 1, None, closed="left")],
        "optimizer": [StrOptions(set(OPTIMIZERS))],
        "lr": [Interval(Real, 0, None, closed="neither")],
        "momentum": [Interval(Real, 0, 1, closed="left")],
        "weight_decay": [Interval(Real, 0, None, closed="left")],
        "patience": [Interval(Integral, 1, None, closed="left")],
        "callbacks": [list, None],
        "random_state": ["random_state"],
        "verbose": ["verbose"],
    }

    def __init__(
        self,
        backbone="tcn",
        backbone_params=None,
        head="task",
        head_hidden=32,
        strategy="replay",
        strategy_params=None,
        window=32,
        rehearsal_size=3000,
        validation_fraction=0.2,
        rehearsal_pool="validation",
        fit_mode="joint",
        batch_size=100,
        max_epochs=30,
        optimizer="adam",
        lr=1e-3,
        momentum=0.9,
        weight_decay=0.0,
        patience=10,
        callbacks=None,
        random_state=None,
        verbose=0,
    ):
        self.backbone = backbone
        self.backbone_params = backbone_params
        self.head = head
        self.head_hidden = head_hidden
        self.strategy = strategy
        self.strategy_params = strategy_params
        self.window = window
        self.rehearsal_size = rehearsal_size
        self.validation_fraction = validation_fraction
        self.rehearsal_pool = rehearsal_pool
        self.fit_mode = fit_mode
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.optimizer = optimizer
        self.lr = lr
        self.momentum = momentum
        self.weight_decay = weight_decay
        self.patience = patience
        self.callbacks = callbacks
        self.random_state = random_state
        self.verbose = verbose

    # ------------------------------------------------------------------ public API

    def fit(self, X, y, task=None, sequence=None):
        """Learn all tasks, jointly or in sequence (``fit_mode``), from scratch.

        ``fit_mode="joint"`` (default): each task's samples are split in time order;
        the network is trained on all training parts plus the rehearsal samples drawn
        from the validation parts. For strategies whose rehearsal samples depend on
        the network (prospective), the dynamics models are fitted, the rehearsal
        samples rebuilt with the trained network, and a second round of training
        follows. ``fit_mode="sequential"``: the tasks are learned one after another
        in order of first appearance, as by :meth:`partial_fit` on an unfitted
        estimator (the same ``random_state`` gives the same model).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Joint angle(s) at each sample.
        task : label or array-like of shape (n_samples,), default=None
            Task of each sample (None: a single task).
        sequence : array-like of shape (n_samples,), default=None
            Trial id of each sample; windows never cross a change of id.

        Returns
        -------
        self : TaskIncrementalRegressor
        """
        self._validate_params()
        learn = self._fit_incremental if self.fit_mode == "sequential" else self._fit_joint
        return self._guarded(learn, X, y, task, sequence, reset=True)

    def partial_fit(self, X, y, task=None, sequence=None):
        """Learn one task (or several, in order of first appearance) incrementally.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
        task : label or array-like of shape (n_samples,), default=None
            None means the single default task ``0``.
        sequence : array-like of shape (n_samples,), default=None

        Returns
        -------
        self : TaskIncrementalRegressor
        """
        first = not hasattr(self, "module_")
        if first:
            self._validate_params()
        return self._guarded(self._fit_incremental, X, y, task, sequence, reset=first)

    def predict(self, X, task=None, sequence=None):
        """Predict the joint angle(s) of each sample from its causal window.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        task : label or array-like of shape (n_samples,), default=None
            Which task head to use; may be None only when one task was learned
            or the head is shared.
        sequence : array-like of shape (n_samples,), default=None

        Returns
        -------
        y_pred : ndarray of shape (n_samples,) or (n_samples, n_outputs)
        """
        windows, task_index = self._inference_inputs(X, task, sequence)
        with torch.inference_mode():
            out = torch.cat([
                self.module_(windows[s : s + _PREDICT_BATCH], task_index[s : s + _PREDICT_BATCH])
                for s in range(0, len(windows), _PREDICT_BATCH)
            ]).numpy().astype(np.float64)
        out = out * self.y_scale_ + self.y_mean_
        return out.ravel() if self._y_1d else out

    def score(self, X, y, task=None, sequence=None, sample_weight=None):
        """R² of :meth:`predict` over all samples (see :func:`skprospective.metrics.r2`).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
        task, sequence : see :meth:`predict`
        sample_weight : ignored, must be None

        Returns
        -------
        score : float
        """
        if sample_weight is not None:
            raise ValueError("sample_weight is not supported.")
        return r2(y, self.predict(X, task=task, sequence=sequence))

    def transform(self, X, task=None, sequence=None):
        """Backbone features ``f_s(window)`` of each sample (e.g. for probes).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        task : label or array-like, default=None
            Only used by task-aware backbones (``strategy="pnn"``); ignored otherwise.
        sequence : array-like of shape (n_samples,), default=None

        Returns
        -------
        features : ndarray of shape (n_samples, n_hidden)
        """
        need_task = self.module_.task_aware_backbone
        windows, index = self._inference_inputs(X, task, sequence, need_task=need_task)
        with torch.inference_mode():
            return torch.cat([
                self.module_.features(
                    windows[s : s + _PREDICT_BATCH],
                    None if index is None else index[s : s + _PREDICT_BATCH],
                )
                for s in range(0, len(windows), _PREDICT_BATCH)
            ]).numpy().astype(np.float64)

    def fit_transform(self, X, y, task=None, sequence=None):
        """:meth:`fit`, then the backbone features of ``X`` (see :meth:`transform`).

        Returns
        -------
        features : ndarray of shape (n_samples, n_hidden)
        """
        return self.fit(X, y, task=task, sequence=sequence).transform(X, sequence=sequence)

    def input_gradient(self, X, y, task=None, sequence=None):
        """Gradient of the summed squared error with respect to the raw input samples.

        The error is measured on the standardised targets (``(y - y_mean_) /
        y_scale_``), so with several outputs each counts in units of its own spread.

        The gradient flows through the causal windows, so each raw sample gets the
        sum of the gradients of every window it appears in. Used by
        :class:`skprospective.preprocessing.FGSM`.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
        task, sequence : see :meth:`predict`

        Returns
        -------
        grad : ndarray of shape (n_samples, n_features)
        """
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        y = np.asarray(y, dtype=np.float64).reshape(len(X), -1)
        task_index = torch.as_tensor(self._task_indices(task, len(X)))
        idx = torch.as_tensor(causal_window_indices(len(X), self.window, check_sequence(sequence, len(X))))
        x_raw = torch.tensor(X, dtype=torch.float32, requires_grad=True)
        scaled = (x_raw - torch.as_tensor(self.x_mean_, dtype=torch.float32)) / torch.as_tensor(
            self.x_scale_, dtype=torch.float32
        )
        target = torch.as_tensor((y - self.y_mean_) / self.y_scale_, dtype=torch.float32)
        with torch.enable_grad():
            loss = ((self.module_(scaled[idx], task_index) - target) ** 2).sum()
            (grad,) = torch.autograd.grad(loss, x_raw)
        return grad.numpy().astype(np.float64)

    def inference_module(self, task=None):
        """A standalone torch module for deployment: raw windows -> raw predictions.

        Parameters
        ----------
        task : label, default=None
            The task head baked into the module.

        Returns
        -------
        module : torch.nn.Module
            In eval mode; ``forward`` takes a float32 tensor
            ``(batch, window, n_features)`` of raw sensor values and returns
            ``(batch, n_outputs)`` raw joint angles. Traceable with ``torch.jit.trace``.
        """
        check_is_fitted(self)
        index = int(self._task_indices(task, 1)[0])
        return _InferenceModule(copy.deepcopy(self.module_), index, self).eval()

    # ---------------------------------------------------------------- internals

    def _get_fitted_state(self):
        """Plain values and tensors that restore this fitted estimator (see save_model)."""
        check_is_fitted(self)
        buffer = None
        if self.buffer_ is not None:
            buffer = {
                "capacity": self.buffer_.capacity,
                "labels": list(self.buffer_.items),
                "offered": [self.buffer_.offered[k] for k in self.buffer_.items],
                "items": [
                    [torch.as_tensor(i.windows), torch.as_tensor(i.targets),
                     torch.as_tensor(i.keys)]
                    for i in self.buffer_.items.values()
                ],
                "extras": [
                    {k: torch.as_tensor(getattr(i, k)) for k in EXTRA_FIELDS
                     if getattr(i, k) is not None}
                    for i in self.buffer_.items.values()
                ],
            }
        state = {
            "tasks": list(self.tasks_),
            "n_features_in": self.n_features_in_,
            "n_outputs": self.n_outputs_,
            "y_1d": self._y_1d,
            "n_runs": len(self.history_),
            "scaling": [to_tensor(getattr(self, k)) for k in _SCALING],
            "module": self.module_.state_dict(),
            "strategy": self.strategy_.state_dict(),
            "buffer": buffer,
            "rehearsal": {
                "labels": list(self.rehearsal_samples_),
                "samples": [list(v) for v in self.rehearsal_samples_.values()],
            },
        }
        if hasattr(self, "feature_names_in_"):
            state["feature_names_in"] = [str(f) for f in self.feature_names_in_]
        return state

    def _set_fitted_state(self, state):
        """Inverse of :meth:`_get_fitted_state`."""
        self.n_features_in_ = state["n_features_in"]
        if "feature_names_in" in state:
            self.feature_names_in_ = np.asarray(state["feature_names_in"], dtype=object)
        self.n_outputs_ = state["n_outputs"]
        self._y_1d = state["y_1d"]
        scaling = [t.numpy() for t in state["scaling"]]
        seed = self._seed()
        self._initialize(None, None, seed, scaling=scaling)
        for label in state["tasks"]:
            self._task_index(label)
        self.module_.load_state_dict(state["module"])
        self.module_.eval()
        self.strategy_.load_state_dict(state["strategy"], self.module_)
        if state["buffer"] is not None:
            self.buffer_ = TaskBalancedReservoir(state["buffer"]["capacity"],
                                                 np.random.default_rng(seed))
            buffer = state["buffer"]
            for label, (w, t, k), extras, offered in zip(
                buffer["labels"], buffer["items"], buffer["extras"], buffer["offered"]
            ):
                self.buffer_.items[label] = RehearsalItems(
                    w.numpy(), t.numpy(), k.numpy(), **{n: v.numpy() for n, v in extras.items()}
                )
                self.buffer_.offered[label] = offered
        self.rehearsal_samples_ = {
            label: tuple(v)
            for label, v in zip(state["rehearsal"]["labels"], state["rehearsal"]["samples"])
        }
        self.history_ = [None] * state["n_runs"]

    def _guarded(self, learn, X, y, task, sequence, reset):
        """Run ``learn``; on any error restore the estimator as it was before."""
        saved = {k: copy.deepcopy(v) for k, v in vars(self).items() if k.endswith("_")}
        saved_private = {k: v for k, v in vars(self).items() if k.startswith("_y_")}
        try:
            X, y, tasks, sequence = self._check_training_data(X, y, task, sequence, reset)
            with torch.random.fork_rng(devices=[]):
                learn(X, y, tasks, sequence)
        except BaseException:
            for key in [k for k in vars(self) if k.endswith("_") or k.startswith("_y_")]:
                delattr(self, key)
            vars(self).update(saved)
            vars(self).update(saved_private)
            raise
        return self

    def _check_training_data(self, X, y, task, sequence, reset):
        if reset:
            for key in [k for k in vars(self) if k.endswith("_") and not k.startswith("__")]:
                delattr(self, key)
        X, y = validate_data(
            self, X, y, reset=reset, multi_output=True, y_numeric=True, dtype=np.float64
        )
        y_1d = y.ndim == 1
        y = y.reshape(len(y), -1)
        if reset:
            self._y_1d = y_1d
            self.n_outputs_ = y.shape[1]
        elif y.shape[1] != self.n_outputs_:
            raise ValueError(
                f"y has {y.shape[1]} output(s), but the estimator was fitted with "
                f"{self.n_outputs_}."
            )
        tasks = task_array(task, len(X))
        sequence = check_sequence(sequence, len(X))
        return X, y, tasks, sequence

    def _strategy_spec(self):
        """Name and parameters of the strategy to build (fixed by subclasses)."""
        return self.strategy, self.strategy_params

    def _seed(self):
        base = check_random_state(self.random_state).randint(np.iinfo(np.int32).max)
        return int(base + 7919 * len(getattr(self, "history_", [])))

    def _initialize(self, X_train, y_train, seed, scaling=None):
        if scaling is None:
            scaling = (X_train.mean(axis=0), _safe_scale(X_train.std(axis=0)),
                       y_train.mean(axis=0), _safe_scale(y_train.std(axis=0)))
        for name, value in zip(_SCALING, scaling):
            setattr(self, name, value)
        torch.manual_seed(seed)
        self.strategy_ = make_strategy(*self._strategy_spec())
        backbone = self.strategy_.make_backbone(
            partial(make_backbone, self.backbone, self.n_features_in_, self.window,
                    **(self.backbone_params or {}))
        )
        self.module_ = MultiTaskNet(
            backbone, self.n_outputs_, self.head_hidden, shared_head=self.head == "shared"
        )
        self.buffer_ = (
            TaskBalancedReservoir(self.rehearsal_size, np.random.default_rng(seed))
            if self.strategy_.uses_rehearsal
            else None
        )
        self.rehearsal_samples_ = {}
        self.tasks_ = []
        self.history_ = []

    def _split_tasks(self, X, y, tasks, sequence):
        """Per task (in order of first appearance): raw train/validation parts."""
        segment = runs(tasks, sequence)
        parts = []
        for label in ordered_unique(tasks):
            mask = tasks == label
            n_train, _ = split_sizes(int(mask.sum()), self.validation_fraction, self.window, label)
            parts.append((label, X[mask], y[mask], segment[mask], n_train))
        return parts

    def _task_tensors(self, label, X, y, segment, n_train):
        """Scaled windows of one task: TaskData, validation items and rehearsal-pool items."""
        start = n_train if self.rehearsal_pool == "validation" else 0
        xs = ((X - self.x_mean_) / self.x_scale_).astype(np.float32)
        ys = ((y - self.y_mean_) / self.y_scale_).astype(np.float32)
        extended = xs[causal_window_indices(len(xs), self.window + 1, segment)]
        same = segment[1:n_train] == segment[: n_train - 1]
        k = np.flatnonzero(same)
        transitions = tuple(torch.as_tensor(a) for a in (xs[k], ys[k], xs[k + 1]))
        horizon = getattr(self.strategy_, "rehearsal_horizon", 1)
        data = TaskData(
            label=label,
            index=self._task_index(label),
            windows=torch.as_tensor(extended[:n_train, 1:]),
            targets=torch.as_tensor(ys[:n_train]),
            transitions=transitions,
            scaling=tuple(getattr(self, name) for name in _SCALING),
            buffer_extras=rehearsal_paths(xs, ys, segment, start, horizon),
            transition_windows=torch.as_tensor(extended[k, 1:]),
        )
        return data, (extended[n_train:], ys[n_train:]), (extended[start:], ys[start:])

    def _task_index(self, label):
        if label not in self.tasks_:
            self.tasks_.append(label)
            self.module_.add_task()
            self.strategy_.add_task(self.module_, len(self.tasks_) - 1)
        return self.tasks_.index(label)

    def _train(self, windows, task_index, targets, valid, describe):
        history = train_module(
            self.module_,
            {"windows": windows, "task": task_index},
            targets,
            valid=valid,
            optimizer=self.optimizer,
            lr=self.lr,
            momentum=self.momentum,
            weight_decay=self.weight_decay,
            batch_size=self.batch_size,
            max_epochs=self.max_epochs,
            patience=self.patience,
            strategy=self.strategy_,
            callbacks=self.callbacks,
            verbose=self.verbose,
            describe=describe,
        )
        self.history_.append(history)

    def _train_g(self, module, X, y, **kwargs):
        """The project's training loop for the strategies' auxiliary models."""
        kwargs.setdefault("patience", self.patience)
        return train_module(module, X, y, verbose=0, **kwargs)

    def _rehearsal_for(self, exclude):
        """Stored rehearsal windows, targets and task indices of all tasks but ``exclude``."""
        windows, targets, index = [], [], []
        if not self.strategy_.trains_on_rehearsal:
            return windows, targets, index
        for label, (w, t) in self.rehearsal_samples_.items():
            if label in exclude:
                continue
            windows.append(w)
            targets.append(t)
            index.append(torch.full((len(w),), self.tasks_.index(label), dtype=torch.long))
        return windows, targets, index

    def _rebuild_rehearsal(self, generator):
        """Refill every task's rehearsal samples with the current network."""
        if self.buffer_ is None:
            return
        if self.buffer_.quota() == 0:
            warnings.warn(
                f"rehearsal_size={self.rehearsal_size} is smaller than the number of tasks "
                f"({len(self.buffer_.items)}): every task's share of the rehearsal budget "
                "is 0, so nothing is rehearsed. Raise rehearsal_size.",
                UserWarning, stacklevel=4,
            )
        self.buffer_.rebalance(self.strategy_.rehearsal_steps(self.buffer_.quota()))
        self.module_.eval()
        for label, items in self.buffer_.items.items():
            self.rehearsal_samples_[label] = self.strategy_.rehearsal(
                self.module_, self.tasks_.index(label), items, self.buffer_.quota(label),
                generator,
            )

    def _fit_incremental(self, X, y, tasks, sequence):
        parts = self._split_tasks(X, y, tasks, sequence)
        for label, Xt, yt, segment, n_train in parts:
            seed = self._seed()
            torch.manual_seed(seed)
            generator = np.random.default_rng(seed)
            if not hasattr(self, "module_"):
                self._initialize(Xt[:n_train], yt[:n_train], seed)
            data, (valid_ext, valid_y), pool = self._task_tensors(label, Xt, yt, segment, n_train)
            self.strategy_.begin_task(self.module_, data, generator)
            windows, targets, index = self._rehearsal_for(exclude={label})
            task_index = torch.full((len(data.windows),), data.index, dtype=torch.long)
            valid_windows = torch.as_tensor(valid_ext[:, 1:])
            valid = (
                {"windows": valid_windows,
                 "task": torch.full((len(valid_windows),), data.index, dtype=torch.long)},
                torch.as_tensor(valid_y),
            )
            self._train(
                torch.cat([data.windows, *windows]),
                torch.cat([task_index, *index]),
                torch.cat([data.targets, *targets]),
                valid,
                describe=f"while learning task {label!r}",
            )
            self.strategy_.end_task(self.module_, data, self._train_g, generator)
            if self.buffer_ is not None:
                self.buffer_.add(label, *pool, **data.buffer_extras)
            self._rebuild_rehearsal(generator)

    def _fit_joint(self, X, y, tasks, sequence):
        parts = self._split_tasks(X, y, tasks, sequence)
        seed = self._seed()
        torch.manual_seed(seed)
        generator = np.random.default_rng(seed)
        train_X = np.concatenate([Xt[:n] for _, Xt, _, _, n in parts])
        train_y = np.concatenate([yt[:n] for _, _, yt, _, n in parts])
        self._initialize(train_X, train_y, seed)
        datas, valid_w, valid_t, valid_y = [], [], [], []
        for label, Xt, yt, segment, n_train in parts:
            data, (valid_ext, vy), pool = self._task_tensors(label, Xt, yt, segment, n_train)
            datas.append(data)
            valid_w.append(torch.as_tensor(valid_ext[:, 1:]))
            valid_t.append(torch.full((len(vy),), data.index, dtype=torch.long))
            valid_y.append(torch.as_tensor(vy))
            if self.buffer_ is not None:
                self.buffer_.add(label, *pool, **data.buffer_extras)
        self._rebuild_rehearsal(generator)
        valid = ({"windows": torch.cat(valid_w), "task": torch.cat(valid_t)}, torch.cat(valid_y))

        def train_round(describe):
            windows, targets, index = self._rehearsal_for(exclude=set())
            self._train(
                torch.cat([d.windows for d in datas] + windows),
                torch.cat(
                    [torch.full((len(d.windows),), d.index, dtype=torch.long) for d in datas]
                    + index
                ),
                torch.cat([d.targets for d in datas] + targets),
                valid,
                describe=describe,
            )

        train_round("while learning all tasks jointly")
        for data in datas:
            self.strategy_.end_task(self.module_, data, self._train_g, generator)
        self._rebuild_rehearsal(generator)
        if getattr(self.strategy_, "rehearsal_depends_on_model", False):
            train_round("in the second joint round (rehearsal rebuilt with the trained model)")
            self._rebuild_rehearsal(generator)

    def _task_indices(self, task, n_samples):
        if task is None:
            if len(self.tasks_) == 1 or self.head == "shared":
                return np.zeros(n_samples, dtype=np.int64)
            raise ValueError(
                f"This estimator learned {len(self.tasks_)} tasks {self.tasks_}; pass task= "
                "to choose the head."
            )
        labels = task_array(task, n_samples)
        lookup = {label: i for i, label in enumerate(self.tasks_)}
        unknown = ordered_unique(label for label in labels if label not in lookup)
        if unknown:
            raise ValueError(f"Unknown task(s) {unknown}; the estimator knows {self.tasks_}.")
        index = np.fromiter((lookup[label] for label in labels), dtype=np.int64, count=n_samples)
        return np.zeros_like(index) if self.head == "shared" else index

    def _inference_inputs(self, X, task, sequence, need_task=True):
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        task_index = (
            torch.as_tensor(self._task_indices(task, len(X))) if need_task else None
        )
        xs = ((X - self.x_mean_) / self.x_scale_).astype(np.float32)
        idx = causal_window_indices(len(xs), self.window, check_sequence(sequence, len(X)))
        return torch.as_tensor(xs[idx]), task_index

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        # transform() gives the backbone's float32 features as float64 arrays.
        tags.transformer_tags = TransformerTags(preserves_dtype=["float64"])
        return tags


def _safe_scale(std):
    return np.where(std > 1e-12, std, 1.0)


class _InferenceModule(torch.nn.Module):
    """Backbone and one head with the estimator's scaling baked in."""

    def __init__(self, module, task_index, estimator):
        super().__init__()
        self.backbone = module.backbone
        self.task_aware = module.task_aware_backbone
        self.task_index = task_index
        self.head = module.heads[0 if module.shared_head else task_index]
        for name in ("x_mean_", "x_scale_", "y_mean_", "y_scale_"):
            self.register_buffer(
                name.rstrip("_"), torch.as_tensor(getattr(estimator, name), dtype=torch.float32)
            )

    def forward(self, windows):
        x = (windows - self.x_mean) / self.x_scale
        if self.task_aware:
            z = self.backbone(x, torch.full((x.shape[0],), self.task_index, dtype=torch.long))
        else:
            z = self.backbone(x)
        return self.head(z) * self.y_scale + self.y_mean

