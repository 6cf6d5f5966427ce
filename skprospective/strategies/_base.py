"""The small interface between the training loop and a continual-learning strategy."""

from dataclasses import dataclass

import torch
from sklearn.base import BaseEstimator


@dataclass
class TaskData:
    """One task's scaled training data, as the strategies see it.

    Attributes
    ----------
    label : object
        The user's task label.
    index : int
        Position of the task in ``tasks_`` (and of its head).
    windows : Tensor of shape (n, window, n_features)
    targets : Tensor of shape (n, n_outputs)
    transitions : tuple of Tensors (x_k, y_k, x_next)
        Consecutive pairs inside one trial, for dynamics models.
    scaling : tuple of ndarrays (x_mean, x_scale, y_mean, y_scale), optional
        The estimator's standardisation (raw = scaled * scale + mean), for
        strategies that work with raw sensor values (a known coupling).
    transition_windows : Tensor of shape (n_transitions, window, n_features), optional
        The causal window ending at each ``x_k`` of ``transitions`` (for dynamics
        models that see a history).
    buffer_extras : dict, optional
        Per-validation-step arrays the rehearsal buffer keeps beside each window
        (see :func:`skprospective.rehearsal.rehearsal_paths`).
    """

    label: object
    index: int
    windows: torch.Tensor
    targets: torch.Tensor
    transitions: tuple
    scaling: tuple = None
    buffer_extras: dict = None
    transition_windows: torch.Tensor = None


class Strategy(BaseEstimator):
    """Base of every continual-learning strategy; on its own, plain fine-tuning.

    A strategy follows the scikit-learn estimator contract: its hyper-parameters are
    its constructor's arguments (``get_params``/``set_params``/``clone`` come from
    :class:`~sklearn.base.BaseEstimator`, as skorch's callbacks borrow them), they are
    checked against ``_parameter_constraints`` when an estimator starts learning, and
    what it learns is stored in attributes ending in ``_``, created by
    :meth:`initialize`. An estimator clones the strategy it is given, so one object
    can configure several estimators; searches reach its parameters as
    ``strategy__<name>``.

    Subclasses override only the hooks they need. The training loop calls, in order:
    :meth:`begin_task`; per batch :meth:`penalty` (added to the loss),
    :meth:`on_gradients` (after backward) and :meth:`on_step` (after the optimiser
    step); :meth:`on_epoch_end` after each epoch; :meth:`on_weights_restored` if early
    stopping put back an earlier epoch's weights; then :meth:`end_task`; then, for
    every seen task, :meth:`rehearsal`.

    What a strategy needs from the estimator is declared by class attributes:

    - ``uses_rehearsal``: keep a rehearsal buffer (task-balanced reservoir);
    - ``trains_on_rehearsal``: add the rehearsal samples to the training batches (GEM
      keeps them as an episodic memory for its gradient constraints instead);
    - ``rehearsal_depends_on_model``: the samples change with the network (imagined
      ones), so joint learning rebuilds them and trains a second round;
    - :attr:`rehearsal_horizon`: recorded steps after each kept step to keep.

    Examples
    --------
    >>> from sklearn.base import clone
    >>> from skprospective.strategies import EWC
    >>> ewc = EWC(ewc_lambda=10.0)
    >>> clone(ewc).set_params(ewc_lambda=100.0).get_params()["ewc_lambda"], ewc.ewc_lambda
    (100.0, 10.0)
    """

    _parameter_constraints: dict = {}

    uses_rehearsal = False
    trains_on_rehearsal = True
    rehearsal_depends_on_model = False

    @property
    def rehearsal_horizon(self):
        """Steps of recorded future the estimator keeps per rehearsal item (1: none)."""
        return 1

    @classmethod
    def _get_test_params(cls, parameter_set="default"):
        """Parameters that make the strategy fast enough for the test suite."""
        return {}

    def initialize(self):
        """Create (or reset) the fitted state; the estimator calls it on its own clone.

        Returns
        -------
        self : Strategy
        """
        return self

    def make_backbone(self, build):
        """The shared backbone; ``build()`` makes the estimator's configured one.

        Architectural strategies (progressive columns) wrap or replace it here.
        """
        return build()

    def rehearsal_steps(self, quota):
        """How many kept time steps a task needs for ``quota`` rehearsal samples."""
        return quota

    def add_task(self, module, index):
        """A new task was registered as ``index`` (its head exists); grow the backbone here.

        Called whenever the estimator meets a new task label, also when a saved model is
        rebuilt before its weights are loaded, so architectural strategies (progressive
        columns) must create the task's parameters here rather than in :meth:`begin_task`.
        """

    def begin_task(self, module, task, generator):
        """Before training on ``task`` (a :class:`TaskData`)."""

    def penalty(self, module):
        """Extra loss term for the current batch, or None."""
        return None

    def on_gradients(self, module):
        """Adjust ``.grad`` of the parameters after backward (e.g. a projection)."""

    def on_step(self, module):
        """After each optimiser step."""

    def on_epoch_end(self, module, epoch):
        """After each training epoch of a run (``epoch`` counts from 1 in every run)."""

    def on_weights_restored(self, module, epoch):
        """Early stopping restored the weights of the end of ``epoch`` (the best one).

        Strategies that accumulate something along the optimiser's path (SI) undo what
        they gathered after that epoch, so it matches the parameters that are kept.
        """

    def end_task(self, module, task, train, generator):
        """After training on ``task``; ``train`` trains a module with the project's loop."""

    def rehearsal(self, module, task_index, items, quota, generator):
        """Rehearsal samples of one task built from its kept steps.

        Returns
        -------
        windows : Tensor of shape (m, window, n_features)
        targets : Tensor of shape (m, n_outputs)
        """
        return _originals(items, quota)

    def state_dict(self):
        """Tensors and plain values that restore the fitted state (for ``save_model``)."""
        return {}

    def load_state_dict(self, state, module):
        """Inverse of :meth:`state_dict` (after :meth:`initialize`)."""


class FineTuning(Strategy):
    """No protection against forgetting: each new task is learned on its own data.

    The lower reference of every continual-learning comparison (``strategy="none"``).

    Examples
    --------
    >>> from skprospective import TaskIncrementalRegressor
    >>> from skprospective.strategies import FineTuning
    >>> TaskIncrementalRegressor(strategy=FineTuning()).strategy
    FineTuning()
    """


def quadratic_penalty(module, importance, anchor):
    """Sum over parameters of ``importance * (theta - anchor) ** 2`` (EWC's and SI's form).

    Parameters without an importance entry (e.g. heads added later) do not count.
    """
    total = 0.0
    for name, p in module.named_parameters():
        weight = importance.get(name)
        if weight is not None:
            total = total + (weight * (p - anchor[name]) ** 2).sum()
    return total


def _originals(items, n):
    n = min(n, len(items))
    return (
        torch.as_tensor(items.windows[:n, 1:]),
        torch.as_tensor(items.targets[:n]),
    )
