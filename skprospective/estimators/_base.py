"""The private base of the task-incremental estimators: parameters, fit template, rollback.

Follows scikit-learn's ``_BaseRidge`` -> ``Ridge``: :class:`_BaseTaskIncremental` holds
everything the estimators share (the common parameters and their constraints, ``fit`` /
``partial_fit`` / ``predict``, the rollback of a failed fit and the two training
procedures); a subclass adds its own parameters and says which strategy it trains with
(:meth:`_BaseTaskIncremental._make_strategy`).

A subclass's ``__init__`` names only its own parameters and passes the rest on with
``**kwargs``; :meth:`_BaseTaskIncremental.__init_subclass__` gives it the full signature
(its own parameters, then the base's as keyword-only) and the shared parameter
documentation, so ``get_params``, ``clone``, ``repr`` and the docs see every parameter
while each is written once.
"""

import copy
import inspect
import warnings
from abc import ABCMeta, abstractmethod
from functools import partial
from numbers import Integral, Real

import numpy as np
import torch
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils import TransformerTags, check_random_state
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from .._utils import limited_threads, ordered_unique, safe_scale
from ..metrics import r2
from ..nn import BACKBONES, InferenceModule, MultiTaskNet, make_backbone
from ..preprocessing import causal_window_indices
from ..rehearsal import TaskBalancedReservoir
from ._engine import LR_SCHEDULES, OPTIMIZERS, train_module
from ._recognizer import RESERVED_TASKS, fit_recognizer, recognizer_kind, recognizer_proba
from ._task_data import prepare_task, split_tasks
from ._validation import check_sequence, task_array

#: ``min_steps="auto"``: this many optimiser steps per this many epochs of ``max_epochs``
#: (2000 at the default 30), in integers so that the default is exactly 2000.
AUTO_MIN_STEPS, AUTO_PER_EPOCHS = 2000, 30

_PREDICT_BATCH = 4096
SCALING = ("x_mean_", "x_scale_", "y_mean_", "y_scale_")

#: The parameters every task-incremental estimator shares, in numpydoc form. Subclass
#: docstrings say ``%(base_parameters)s`` where they go.
BASE_PARAMETERS = """\
    backbone : {"tcn", "lstm", "transformer", "mlp", "linear"}, default="tcn"
        Shared backbone ``f_s``.
    backbone_params : dict, default=None
        Keyword arguments of the backbone (e.g. ``{"channels": 32, "n_blocks": 3}``).
    head : {"task", "shared"}, default="task"
        One head per task, or a single head shared by all tasks (ablation).
    head_hidden : int, default=32
        Hidden width of each two-layer head.
    head_init : {"random", "previous"}, default="random"
        How a new task's head starts. ``"random"``: a fresh initialisation (the
        paper's). ``"previous"``: a copy of the head of the task learned last, which
        already reads the shared features (every task predicts the same joints). With
        :meth:`fit` in ``fit_mode="joint"`` every head then starts as the first one.
        ``benchmarks/accuracy/results.md`` (variant ``new0+head_previous``) measures it
        against the random start.
    window : int, default=32
        Length of the causal window of sensor samples. It is counted in samples, so
        its span is ``window / sampling rate``: 32 samples are 0.32 s at 100 Hz and
        0.53 s at 60 Hz. Choose it as a span of about a third of a second or more: on
        EPIC's treadmill walking (100 Hz) halving or doubling it left the accuracy
        unchanged, while on CMU (60 Hz) halving it lost accuracy (the window ablations in
        ``benchmarks/accuracy/results.md``). Every task needs more than
        ``window / (1 - validation_fraction)`` samples (its training part must hold a
        window), so the shortest task bounds it.
    rehearsal_size : int, default=3000
        Maximum number of rehearsal samples over all tasks (the paper's 3k),
        shared equally between tasks.
    validation_fraction : float, default=0.2
        Final share of each task's samples (in time order) used for validation
        (early stopping) and, by default, as the pool of rehearsal time steps.
    rehearsal_pool : {"validation", "all"}, default="all"
        Which time steps of a task the reservoir samples from: all of the task's
        samples (as experience replay usually does; the default) or only its validation
        part, the last ``validation_fraction`` (``"validation"``: Algorithm 1 of the
        paper, the paper's setting). On short tasks the validation part is a few gait
        cycles, so ``"all"`` rehearses far more of each task; the measurements behind
        the default are in ``benchmarks/accuracy/results.md``.
    fit_mode : {"joint", "sequential"}, default="joint"
        What :meth:`fit` does with several tasks. ``"joint"``: learn them together
        (multitask learning; no strategy has anything to protect, so EWC/SI penalties
        and GEM's projection never act). ``"sequential"``: learn them one after
        another in order of first appearance, exactly as :meth:`partial_fit` on an
        unfitted estimator, so that ``GridSearchCV``/``cross_validate`` over a
        strategy's parameters tune and score the continual-learning behaviour (see
        :func:`skprospective.evaluation.task_holdout_split` for a matching ``cv``).
    batch_size : int, default=100
        Mini-batch size of every training run.
    max_epochs : int, default=30
        Epochs per task (per training round for :meth:`fit`).
    optimizer : {"adam", "sgd"}, default="adam"
        ``"sgd"`` with ``lr=1e-4``, ``momentum=0.9`` and ``batch_size=100`` is the
        paper's setting. Adam with ``lr=1e-3`` is the default because on the EPIC
        treadmill data (5 speeds in sequence) it ended within 0.014 R² of a per-task
        Ridge on every speed within 30 epochs per task, where the paper's SGD setting
        with the same budget fell 0.114 short (``benchmarks/epic_floor/results.md``).
        Targets are standardised, so SGD's effective step is ``1 / y_scale_**2`` of
        the same ``lr`` on a loss in degrees².
    lr : float, default=1e-3
        Learning rate of the optimiser.
    momentum : float, default=0.9
        Momentum of ``"sgd"`` (unused by Adam).
    weight_decay : float, default=1e-3
        L2 penalty (the optimiser's ``weight_decay``, on every parameter of the model).
        It makes the model depend far less on its initialisation: on the OpenCap
        activities the last task's R² moved over seeds several times as much without
        it, and the mean R² rose above a per-task random forest's with it. 0.0 is the
        paper's setting (it names no penalty) and the default before 0.1;
        ``benchmarks/accuracy/results.md`` (variants ``new1`` and ``new+wd*``) holds
        the measurements behind the default.
    patience : int, default=10
        Early-stopping patience in epochs on the validation loss.
    min_steps : int or "auto", default="auto"
        At least this many optimiser steps per training run (task): a short task is
        trained for more epochs than ``max_epochs`` until it has had them, and early
        stopping does not stop it before. ``"auto"`` is ``ceil(max_epochs * 2000 / 30)``:
        2000 steps at the default 30 epochs, proportionally fewer for a smaller
        budget. 30 epochs of a task of a few hundred samples are only about 90 steps,
        too few to learn it (the measurements behind the default are in
        ``benchmarks/accuracy/results.md``). 0 (the paper's setting, and the default
        before 0.1) leaves the budget to ``max_epochs``.
    lr_schedule : {"constant", "cosine", "plateau"}, default="constant"
        How the learning rate moves within each training run (each task, and each
        round of :meth:`fit`, starts again at ``lr``). ``"constant"`` is the paper's
        setting. ``"cosine"`` anneals it to 0 over the run's epoch budget
        (``max_epochs``, or more under ``min_steps``); ``"plateau"`` halves it after
        ``patience // 2`` epochs without a better validation loss. The rate of every
        epoch is in ``history_`` as ``event_lr``. ``benchmarks/accuracy/results.md``
        (variants ``new0+cosine`` and ``new0+plateau``) measures them against the
        constant rate.
    callbacks : list of skorch callbacks, default=None
        Passed to every skorch training run (one per task and round).
    random_state : int, RandomState instance or None, default=None
        Seeds weight initialisation, batch order and reservoir sampling. On tasks of a
        few hundred samples the initialisation made most of the spread over seeds
        without the weight decay, the batch order little
        (``benchmarks/accuracy/results.md``, the ``_fixed`` variants); ``weight_decay``
        narrows it.
    recognizer : {"summary", "features", "windows"} or None, default="summary"
        The mode recogniser learned with the tasks, so that ``predict(X, task="auto")``
        can route each window to the head of its recognised task (task-free inference).
        ``"summary"``: a linear classifier (see ``recognizer_classifier``) of each
        channel's mean, sd, newest value, minimum and maximum over the window, solved in
        closed form or to its optimum; few parameters, so it generalises from a few
        trials per mode.
        ``"features"``: a small classifier on the shared backbone's features (nearly free
        at inference: the features are computed anyway, but they are shaped for the
        regression and fit the training trials). ``"windows"``: a small TCN of its own on
        the windows. ``benchmarks/task_free/results.md`` compares them on the shared
        datasets. A task-aware backbone (PNN's) has no task-free features, so
        ``"features"`` becomes ``"windows"`` there. The recogniser is retrained after
        every task on the task's windows and the rehearsal samples of the earlier ones,
        so without rehearsal it forgets earlier modes too. None: no recogniser. A model
        with one task or a shared head needs none.
    recognizer_epochs : int, default=60
        Training epochs of a network recogniser (``"features"``, ``"windows"``) after
        each task (its own early stopping may end them sooner); the ``"summary"``
        recogniser is solved exactly and does not use it. 20 left the feature classifier
        unsure (accuracy 0.72) on two modes that one sensor's level tells apart, where 60
        reached 1.0
        (``tests/evaluation/test_task_free.py`` is that stream).
    recognizer_window : int, "auto" or None, default=None
        Samples per summary of the ``"summary"`` recogniser (the other kinds ignore it).
        None: one summary of all it reads (the whole ``window``, or the newest
        ``recognizer_span`` samples). An int ``L`` below that: the linear classifier
        is fitted on the newest ``L`` samples of each training window, and a window's
        logits are the mean of those of its sub-windows of ``L`` samples (``window - L +
        1`` of them, or ``recognizer_span - L + 1``; ``SummaryClassifier(length=L)``):
        the evidence still spans what the recogniser reads, but each summary mixes less
        of the previous activity just after a change of mode. ``"auto"``: half of what
        it reads (16 of the default 32), or one summary when that is below 4 samples. A
        trade-off, not a free gain: ``benchmarks/recognizer_training/results.md``
        compares the lengths on the same recogniser training windows of every shared
        dataset (half the window recognises the OpenCap activities and the CMU modes
        better in steady state, and switches sooner on CMU; it recognises EPIC's
        neighbouring treadmill speeds slightly worse and switches later there),
        ``benchmarks/task_free/results.md`` on the task-free streams (where it also
        costs the soft-blended R² a little).
    recognizer_span : int or None, default=None
        The ``"summary"`` recogniser (the other kinds ignore it) reads only the newest
        ``recognizer_span`` samples of each window (its sub-windows of
        ``recognizer_window``, or one summary of them); None (or a span not shorter than
        ``window``): the whole window. The span
        the evidence covers sets how soon the recogniser follows a change of mode,
        independently of the regression's ``window``. A trade-off:
        ``benchmarks/recognizer_training/results.md`` measures it on every shared
        dataset (a short span switches sooner where the modes differ clearly, as the
        CMU clips and the running speeds do, and with more false switches, and it
        cannot tell EPIC's neighbouring treadmill speeds apart).
    recognizer_classifier : {"lda", "logistic"}, default="lda"
        The linear classifier of the ``"summary"`` recogniser's statistics (the other
        kinds ignore it). ``"lda"``: linear discriminant analysis, one covariance pooled
        over the modes and shrunk by the Ledoit-Wolf estimate, equal priors
        (scikit-learn's ``LinearDiscriminantAnalysis(solver="lsqr",
        shrinkage="auto")``), solved in closed form: the classic classifier of
        prosthesis intent recognition. ``"logistic"``: the L2 multinomial logistic
        regression solved by lbfgs (``C=1``, classes weighted by inverse frequency), the
        default before LDA. Both give the same linear layer, so the artifact and its
        step cost do not change. ``benchmarks/recognizer_training/results.md`` compares
        them on the same windows of every shared dataset, and
        ``benchmarks/task_free/results.md`` on the task-free streams (LDA recognises the
        modes better in steady state and switches sooner on each; its probabilities are
        sharper, so a short misrecognition passes the decision threshold more often).
    recognizer_clip : float or None, default=6.0
        Limit, in training sds from the training mean, of each standardised statistic
        the ``"summary"`` recogniser's linear classifier reads (the other kinds ignore
        it); None: no limit (the behaviour before the parameter). A linear classifier
        extrapolates: a glitch in one channel (a spike tens of sds out of anything in
        training) outvotes every other channel and switches the mode. The classifier is
        fitted on the statistics as they are; the limit applies when it runs (in an
        exported artifact too: two element-wise operations).
        ``benchmarks/recognizer_clip/results.md`` compares limits (and fitting on the
        limited statistics) on the same windows of every shared dataset.
    n_threads : int, "auto" or None, default="auto"
        Threads of torch's intra-op pool (and of the BLAS/OpenMP pools, through
        threadpoolctl) while the estimator fits, predicts or transforms; the caller's
        settings are restored afterwards. ``"auto"`` is 1: these networks are small, so
        a second thread barely speeds up a training alone, and two trainings on two
        cores (``GridSearchCV(n_jobs=2)``, a process pool, a Dask worker per core) then
        do not fight over the cores (``benchmarks/scale/results.md``). None leaves
        torch's setting alone. The same ``random_state`` gives the same model only at
        the same thread count: more threads sum in another order, and training
        amplifies the last-digit differences (``benchmarks/seed_spread/results.md``).
    verbose : int, default=0
        1 prints skorch's epoch table, 2 adds a progress bar.
"""

#: The fitted attributes every task-incremental estimator has, in numpydoc form.
BASE_ATTRIBUTES = """\
    tasks_ : list
        Task labels in the order they were first seen.
    n_features_in_ : int
        Number of sensor channels seen during the first fit.
    feature_names_in_ : ndarray of str
        Only when ``X`` had string column names.
    n_outputs_ : int
        Number of joint angles predicted.
    module_ : MultiTaskNet
        The fitted torch network (backbone and heads).
    strategy_ : Strategy
        The fitted strategy (a clone of the one configured).
    buffer_ : TaskBalancedReservoir or None
        Kept time steps of every task (scaled), None without rehearsal.
    recognizer_ : torch.nn.Module or None
        The mode recogniser (see ``recognizer``), None when there is none.
    rehearsal_samples_ : dict
        Task label -> (windows, targets) rehearsed when the next task is learned.
    history_ : list of skorch History
        One per training run.
    x_mean_, x_scale_, y_mean_, y_scale_ : ndarray
        Standardisation statistics.
"""


def _compose_signature(cls):
    """``cls.__init__``'s own parameters, then every inherited one as keyword-only.

    With a ``_strategy_class``, the own parameters are that strategy's constructor's.
    """
    source = cls._strategy_class.__init__ if cls._strategy_class else cls.__init__
    own = inspect.signature(source)
    params = [p if p.name == "self" or not cls._strategy_class else p.replace(kind=p.KEYWORD_ONLY)
              for p in own.parameters.values() if p.kind is not p.VAR_KEYWORD]
    names = {p.name for p in params}
    for base in cls.__mro__[1:]:
        init = base.__dict__.get("__init__")
        if init is None:
            continue
        for p in inspect.signature(init).parameters.values():
            if p.name not in names and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
                params.append(p.replace(kind=p.KEYWORD_ONLY))
                names.add(p.name)
        if base is _BaseTaskIncremental:
            break
    return own.replace(parameters=params)


def _docstring_section(doc, title):
    """The body of the numpydoc section ``title`` of ``doc`` (up to the next section)."""
    lines = doc.splitlines(keepends=True)

    def is_header(i):
        return (i + 1 < len(lines) and lines[i].strip() and set(lines[i + 1].strip()) == {"-"}
                and len(lines[i + 1].strip()) >= 3)

    start = next(i + 2 for i in range(len(lines)) if is_header(i) and lines[i].strip() == title)
    end = next((i for i in range(start, len(lines)) if is_header(i)), len(lines))
    return "".join(lines[start:end]).rstrip() + "\n"


class _BaseTaskIncremental(RegressorMixin, BaseEstimator, metaclass=ABCMeta):
    """Shared parameters, fit template and training procedures (see the module docstring).

    Subclasses implement :meth:`_make_strategy`.
    """

    _parameter_constraints: dict = {
        "backbone": [StrOptions(set(BACKBONES))],
        "backbone_params": [dict, None],
        "head": [StrOptions({"task", "shared"})],
        "head_hidden": [Interval(Integral, 1, None, closed="left")],
        "head_init": [StrOptions({"random", "previous"})],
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
        "min_steps": [Interval(Integral, 0, None, closed="left"), StrOptions({"auto"})],
        "lr_schedule": [StrOptions(set(LR_SCHEDULES))],
        "recognizer": [StrOptions({"features", "summary", "windows"}), None],
        "recognizer_epochs": [Interval(Integral, 1, None, closed="left")],
        "recognizer_window": [Interval(Integral, 1, None, closed="left"),
                              StrOptions({"auto"}), None],
        "recognizer_span": [Interval(Integral, 1, None, closed="left"), None],
        "recognizer_classifier": [StrOptions({"lda", "logistic"})],
        "recognizer_clip": [Interval(Real, 0, None, closed="neither"), None],
        "callbacks": [list, None],
        "random_state": ["random_state"],
        "n_threads": [Interval(Integral, 1, None, closed="left"), StrOptions({"auto"}), None],
        "verbose": ["verbose"],
    }

    @abstractmethod
    def __init__(
        self,
        *,
        backbone="tcn",
        backbone_params=None,
        head="task",
        head_hidden=32,
        head_init="random",
        window=32,
        rehearsal_size=3000,
        validation_fraction=0.2,
        rehearsal_pool="all",
        fit_mode="joint",
        batch_size=100,
        max_epochs=30,
        optimizer="adam",
        lr=1e-3,
        momentum=0.9,
        weight_decay=1e-3,
        patience=10,
        min_steps="auto",
        lr_schedule="constant",
        callbacks=None,
        random_state=None,
        recognizer="summary",
        recognizer_epochs=60,
        recognizer_window=None,
        recognizer_span=None,
        recognizer_classifier="lda",
        recognizer_clip=6.0,
        n_threads="auto",
        verbose=0,
    ):
        self.backbone = backbone
        self.backbone_params = backbone_params
        self.head = head
        self.head_hidden = head_hidden
        self.head_init = head_init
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
        self.min_steps = min_steps
        self.lr_schedule = lr_schedule
        self.callbacks = callbacks
        self.random_state = random_state
        self.recognizer = recognizer
        self.recognizer_epochs = recognizer_epochs
        self.recognizer_window = recognizer_window
        self.recognizer_span = recognizer_span
        self.recognizer_classifier = recognizer_classifier
        self.recognizer_clip = recognizer_clip
        self.n_threads = n_threads
        self.verbose = verbose

    #: A strategy class whose constructor parameters are the estimator's own parameters
    #: (see ProspectiveRehearsalRegressor), or None.
    _strategy_class = None

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "__init__" in cls.__dict__:
            cls.__init__.__signature__ = _compose_signature(cls)
        if cls.__doc__:
            # The blank line after each block ends the numpydoc section.
            doc = (cls.__doc__.replace("    %(base_parameters)s\n", BASE_PARAMETERS + "\n")
                   .replace("    %(base_attributes)s\n", BASE_ATTRIBUTES + "\n"))
            if cls._strategy_class is not None:
                doc = doc.replace("    %(strategy_parameters)s\n",
                                  _docstring_section(cls._strategy_class.__doc__, "Parameters"))
            cls.__doc__ = doc

    @abstractmethod
    def _make_strategy(self):
        """A fresh, validated and initialised strategy object for this estimator."""

    @classmethod
    def _get_test_params(cls, parameter_set="default"):
        """Small budgets for the test suite.

        ``"default"``: a few seconds for a few hundred samples per task (the mode
        recogniser trains 5 epochs: tests of its accuracy ask for more);
        ``"checks"``: scikit-learn's estimator checks (tiny random data sets).
        """
        if parameter_set == "checks":
            return {"window": 3, "max_epochs": 2, "min_steps": 0, "batch_size": 32,
                    "random_state": 0}
        return {"window": 8, "max_epochs": 2, "min_steps": 0, "batch_size": 64,
                "random_state": 0, "recognizer_epochs": 5}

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
        self : object
            The fitted estimator.
        """
        self._validate_params()
        learn = self._fit_incremental if self.fit_mode == "sequential" else self._fit_joint
        return self._guarded(learn, X, y, task, sequence, reset=True)

    def partial_fit(self, X, y, task=None, sequence=None):
        """Learn one task (or several, in order of first appearance) incrementally.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Joint angle(s) at each sample.
        task : label or array-like of shape (n_samples,), default=None
            None means the single default task ``0``.
        sequence : array-like of shape (n_samples,), default=None
            Trial id of each sample; windows never cross a change of id.

        Returns
        -------
        self : object
            The updated estimator.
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
            Time-ordered sensor samples.
        task : label, array-like of shape (n_samples,), "auto" or "soft", default=None
            Which task head to use; may be None only when one task was learned
            or the head is shared. ``"auto"``: each window goes to the head of the task
            the mode recogniser finds most likely (task-free inference, decided window
            by window, without decisions over time); ``"soft"``: the heads' predictions
            blended by the recogniser's probabilities.
        sequence : array-like of shape (n_samples,), default=None
            Trial id of each sample; windows never cross a change of id.

        Returns
        -------
        y_pred : ndarray of shape (n_samples,) or (n_samples, n_outputs)
            Predicted joint angle(s), in the units of ``y``.
        """
        if isinstance(task, str) and task == "soft":
            windows, _ = self._inference_inputs(X, None, sequence, need_task=False)
            with limited_threads(self.n_threads):
                proba = torch.as_tensor(self._task_proba(windows), dtype=torch.float32)
                out = sum(_batched(self.module_, windows, torch.full(
                    (len(windows),), t, dtype=torch.long)) * proba[:, [t]].numpy()
                    for t in range(len(self.tasks_)))
        else:
            windows, task_index = self._inference_inputs(X, task, sequence)
            with limited_threads(self.n_threads):
                out = _batched(self.module_, windows, task_index)
        out = out * self.y_scale_ + self.y_mean_
        return out.ravel() if self._y_1d else out

    def predict_task_proba(self, X, sequence=None):
        """Probability of each task for each sample's window, from the mode recogniser.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        sequence : array-like of shape (n_samples,), default=None
            Trial id of each sample.

        Returns
        -------
        proba : ndarray of shape (n_samples, n_tasks)
            Columns in the order of ``tasks_``; rows sum to 1.
        """
        windows, _ = self._inference_inputs(X, None, sequence, need_task=False)
        with limited_threads(self.n_threads):
            return self._task_proba(windows)

    def predict_task(self, X, sequence=None):
        """The most likely task of each sample's window (the mode recogniser's decision).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        sequence : array-like of shape (n_samples,), default=None
            Trial id of each sample.

        Returns
        -------
        task : ndarray of shape (n_samples,), dtype object
            Labels from ``tasks_``.
        """
        proba = self.predict_task_proba(X, sequence=sequence)
        return np.array(self.tasks_, dtype=object)[proba.argmax(axis=1)]

    def _task_proba(self, windows):
        if getattr(self, "recognizer_", None) is None:
            reason = ("it learned one task" if len(self.tasks_) < 2 else
                      "its head is shared" if self.head == "shared" else
                      "recognizer=None")
            raise ValueError(f"task='auto'/'soft' and predict_task need a mode recogniser; "
                             f"this estimator has none ({reason}).")
        return recognizer_proba(self, windows)

    def score(self, X, y, task=None, sequence=None, sample_weight=None):
        """R² of :meth:`predict` over all samples (see :func:`skprospective.metrics.r2`).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            True joint angle(s).
        task : label or array-like of shape (n_samples,), default=None
            See :meth:`predict`.
        sequence : array-like of shape (n_samples,), default=None
            See :meth:`predict`.
        sample_weight : None
            Not supported; must be None.

        Returns
        -------
        score : float
            R² over all samples (uniform average over outputs).
        """
        if sample_weight is not None:
            raise ValueError("sample_weight is not supported.")
        return r2(y, self.predict(X, task=task, sequence=sequence))

    def transform(self, X, task=None, sequence=None):
        """Backbone features ``f_s(window)`` of each sample (e.g. for probes).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        task : label or array-like, default=None
            Only used by task-aware backbones (``strategy="pnn"``); ignored otherwise.
        sequence : array-like of shape (n_samples,), default=None
            Trial id of each sample.

        Returns
        -------
        features : ndarray of shape (n_samples, n_hidden)
            The shared backbone's output for each sample's window.
        """
        check_is_fitted(self)
        need_task = self.module_.task_aware_backbone
        windows, index = self._inference_inputs(X, task, sequence, need_task=need_task)
        with limited_threads(self.n_threads):
            return _batched(self.module_.features, windows, index)

    def fit_transform(self, X, y, task=None, sequence=None):
        """:meth:`fit`, then the backbone features of ``X`` (see :meth:`transform`).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Joint angle(s) at each sample.
        task : label or array-like of shape (n_samples,), default=None
            Task of each sample.
        sequence : array-like of shape (n_samples,), default=None
            Trial id of each sample.

        Returns
        -------
        features : ndarray of shape (n_samples, n_hidden)
            The fitted backbone's output for each sample's window.
        """
        return self.fit(X, y, task=task, sequence=sequence).transform(X, sequence=sequence)

    def input_gradient(self, X, y, task=None, sequence=None):
        """Gradient of the summed squared error with respect to the raw input samples.

        The error is measured on the standardised targets (``(y - y_mean_) /
        y_scale_``), so with several outputs each counts in units of its own spread.
        The gradient flows through the causal windows, so each raw sample gets the
        sum of the gradients of every window it appears in. Used by
        :class:`skprospective.evaluation.FGSM`.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Time-ordered sensor samples.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            True joint angle(s).
        task : label or array-like of shape (n_samples,), default=None
            See :meth:`predict`.
        sequence : array-like of shape (n_samples,), default=None
            See :meth:`predict`.

        Returns
        -------
        grad : ndarray of shape (n_samples, n_features)
            Gradient of the loss with respect to each raw sample.
        """
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        y = np.asarray(y, dtype=np.float64).reshape(len(X), -1)
        task_index = torch.as_tensor(self._task_indices(task, len(X)))
        idx = torch.as_tensor(
            causal_window_indices(len(X), self.window, check_sequence(sequence, len(X))))
        x_raw = torch.tensor(X, dtype=torch.float32, requires_grad=True)
        scaled = (x_raw - torch.as_tensor(self.x_mean_, dtype=torch.float32)) / torch.as_tensor(
            self.x_scale_, dtype=torch.float32
        )
        target = torch.as_tensor((y - self.y_mean_) / self.y_scale_, dtype=torch.float32)
        with torch.enable_grad(), limited_threads(self.n_threads):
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
        module : skprospective.nn.InferenceModule
            In eval mode; ``forward`` takes a float32 tensor
            ``(batch, window, n_features)`` of raw sensor values and returns
            ``(batch, n_outputs)`` raw joint angles. Traceable with ``torch.jit.trace``.
        """
        check_is_fitted(self)
        index = int(self._task_indices(task, 1)[0])
        return InferenceModule(copy.deepcopy(self.module_), index,
                               *(getattr(self, name) for name in SCALING)).eval()

    # ---------------------------------------------------------------- internals

    def _guarded(self, learn, X, y, task, sequence, reset):
        """Run ``learn``; on any error restore the estimator as it was before."""
        saved = {k: copy.deepcopy(v) for k, v in vars(self).items() if k.endswith("_")}
        saved_private = {k: v for k, v in vars(self).items() if k.startswith("_y_")}
        try:
            X, y, tasks, sequence = self._check_training_data(X, y, task, sequence, reset)
            with torch.random.fork_rng(devices=[]), limited_threads(self.n_threads):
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
        reserved = [t for t in RESERVED_TASKS if np.any(tasks == t)]
        if reserved:
            raise ValueError(f"Task label(s) {reserved} are reserved: predict(task='auto') "
                             "routes by the mode recogniser and task='soft' blends heads. "
                             "Rename the task.")
        sequence = check_sequence(sequence, len(X))
        return X, y, tasks, sequence

    def _seed(self):
        base = check_random_state(self.random_state).randint(np.iinfo(np.int32).max)
        return int(base + 7919 * len(getattr(self, "history_", [])))

    def _initialize(self, X_train, y_train, seed, scaling=None):
        if scaling is None:
            scaling = (X_train.mean(axis=0), safe_scale(X_train.std(axis=0)),
                       y_train.mean(axis=0), safe_scale(y_train.std(axis=0)))
        for name, value in zip(SCALING, scaling):
            setattr(self, name, value)
        torch.manual_seed(seed)
        self.strategy_ = self._make_strategy()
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
        self.recognizer_ = None
        self.tasks_ = []
        self.history_ = []

    def _prepare(self, split):
        return prepare_task(
            split, self._task_index(split.label),
            scaling=tuple(getattr(self, name) for name in SCALING), window=self.window,
            rehearsal_pool=self.rehearsal_pool, horizon=self.strategy_.rehearsal_horizon,
            feature_names=(tuple(str(f) for f in self.feature_names_in_)
                           if hasattr(self, "feature_names_in_") else None),
        )

    def _task_index(self, label):
        if label not in self.tasks_:
            self.tasks_.append(label)
            self.module_.add_task(copy_last=self.head_init == "previous")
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
            min_steps=self._min_steps(),
            lr_schedule=self.lr_schedule,
            strategy=self.strategy_,
            callbacks=self.callbacks,
            verbose=self.verbose,
            describe=describe,
        )
        self.history_.append(history)

    def _min_steps(self):
        """The minimum number of optimiser steps per training run ``min_steps`` means."""
        if self.min_steps == "auto":
            return -(-self.max_epochs * AUTO_MIN_STEPS // AUTO_PER_EPOCHS)  # ceil
        return int(self.min_steps)

    def _train_auxiliary(self, module, X, y, **kwargs):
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

    def _offer(self, label, prepared):
        if self.buffer_ is not None:
            self.buffer_.add(label, prepared.pool_windows, prepared.pool_targets,
                             **prepared.data.buffer_extras)

    def _fit_incremental(self, X, y, tasks, sequence):
        splits = split_tasks(X, y, tasks, sequence, self.validation_fraction, self.window)
        for split in splits:
            seed = self._seed()
            torch.manual_seed(seed)
            generator = np.random.default_rng(seed)
            if not hasattr(self, "module_"):
                self._initialize(split.X[:split.n_train], split.y[:split.n_train], seed)
            prepared = self._prepare(split)
            data = prepared.data
            self.strategy_.begin_task(self.module_, data, generator)
            windows, targets, index = self._rehearsal_for(exclude={split.label})
            task_index = torch.full((len(data.windows),), data.index, dtype=torch.long)
            valid = (
                {"windows": prepared.valid_windows,
                 "task": torch.full((len(prepared.valid_windows),), data.index,
                                    dtype=torch.long)},
                prepared.valid_targets,
            )
            self._train(
                torch.cat([data.windows, *windows]),
                torch.cat([task_index, *index]),
                torch.cat([data.targets, *targets]),
                valid,
                describe=f"while learning task {split.label!r}",
            )
            self.strategy_.end_task(self.module_, data, self._train_auxiliary, generator)
            self._offer(split.label, prepared)
            self._rebuild_rehearsal(generator)
            others = [(w, self.tasks_.index(label)) for label, (w, _) in
                      self.rehearsal_samples_.items() if label != split.label]
            self._update_recognizer([(data.windows, data.index), *others], seed)

    def _fit_joint(self, X, y, tasks, sequence):
        splits = split_tasks(X, y, tasks, sequence, self.validation_fraction, self.window)
        seed = self._seed()
        torch.manual_seed(seed)
        generator = np.random.default_rng(seed)
        train_X = np.concatenate([s.X[:s.n_train] for s in splits])
        train_y = np.concatenate([s.y[:s.n_train] for s in splits])
        self._initialize(train_X, train_y, seed)
        prepared = []
        for split in splits:
            part = self._prepare(split)
            prepared.append(part)
            self._offer(split.label, part)
        self._rebuild_rehearsal(generator)
        datas = [p.data for p in prepared]
        valid = (
            {"windows": torch.cat([p.valid_windows for p in prepared]),
             "task": torch.cat([torch.full((len(p.valid_targets),), p.data.index,
                                           dtype=torch.long) for p in prepared])},
            torch.cat([p.valid_targets for p in prepared]),
        )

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
            self.strategy_.end_task(self.module_, data, self._train_auxiliary, generator)
        self._rebuild_rehearsal(generator)
        if self.strategy_.rehearsal_depends_on_model:
            train_round("in the second joint round (rehearsal rebuilt with the trained model)")
            self._rebuild_rehearsal(generator)
        self._update_recognizer([(d.windows, d.index) for d in datas], seed)

    def _update_recognizer(self, parts, seed):
        """Retrain the mode recogniser on (windows, task index) parts of every known task."""
        if recognizer_kind(self) is None:
            self.recognizer_ = None
            return
        windows = torch.cat([w for w, _ in parts])
        labels = torch.cat([torch.full((len(w),), i, dtype=torch.long) for w, i in parts])
        self.recognizer_ = fit_recognizer(self, windows, labels, seed + 104729)

    def _task_indices(self, task, n_samples, windows=None):
        if isinstance(task, str) and task in RESERVED_TASKS:
            if windows is None or task == "soft":
                raise ValueError(f"task={task!r} is for predict; here name the task head.")
            return self._task_proba(windows).argmax(axis=1).astype(np.int64)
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
        xs = ((X - self.x_mean_) / self.x_scale_).astype(np.float32)
        idx = causal_window_indices(len(xs), self.window, check_sequence(sequence, len(X)))
        windows = torch.as_tensor(xs[idx])
        task_index = (
            torch.as_tensor(self._task_indices(task, len(X), windows)) if need_task else None
        )
        return windows, task_index

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        # transform() gives the backbone's float32 features as float64 arrays.
        tags.transformer_tags = TransformerTags(preserves_dtype=["float64"])
        return tags


def _batched(forward, windows, task_index):
    """``forward(windows, task_index)`` in chunks, as one float64 array."""
    with torch.inference_mode():
        return torch.cat([
            forward(windows[s : s + _PREDICT_BATCH],
                    None if task_index is None else task_index[s : s + _PREDICT_BATCH])
            for s in range(0, len(windows), _PREDICT_BATCH)
        ]).numpy().astype(np.float64)
