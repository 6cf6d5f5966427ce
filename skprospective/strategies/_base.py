"""The small interface between the training loop and a continual-learning strategy."""

from dataclasses import dataclass

import torch
from sklearn.base import BaseEstimator


@dataclass
class TaskData:
    """One task's scaled training data, as the strategies see it.

    The estimator builds it; a strategy reads the fields of the same names.

    Parameters
    ----------
    label : object
        The user's task label.
    index : int
        Position of the task in ``tasks_`` (and of its head).
    windows : Tensor of shape (n, window, n_features)
        The task's scaled training windows.
    targets : Tensor of shape (n, n_outputs)
        Their scaled targets.
    transitions : tuple of Tensors (x_k, y_k, x_next)
        Consecutive pairs inside one trial, for dynamics models.
    scaling : tuple of ndarrays (x_mean, x_scale, y_mean, y_scale), optional
        The estimator's standardisation (raw = scaled * scale + mean), for
        strategies that work with raw sensor values (a known coupling).
    buffer_extras : dict, optional
        Per-validation-step arrays the rehearsal buffer keeps beside each window
        (see :func:`skprospective.rehearsal.rehearsal_paths`).
    transition_windows : Tensor of shape (n_transitions, window, n_features), optional
        The causal window ending at each ``x_k`` of ``transitions`` (for dynamics
        models that see a history).
    series : tuple of (Tensor, Tensor, ndarray), optional
        The training part as time series: scaled samples ``(n, n_features)``, scaled
        targets ``(n, n_outputs)`` and the run id of each sample (for multi-step
        dynamics losses and couplings learned from the recording).
    feature_names : tuple of str, optional
        The estimator's input column names, when it saw them.
    valid_transitions : tuple of Tensors (x_k, y_k, x_next), optional
        Consecutive pairs inside one trial of the task's validation part (held out of
        training), for judging a dynamics model on transitions it did not see.
    valid_transition_windows : Tensor of shape (n_valid_transitions, window, n_features), optional
        The causal window ending at each ``x_k`` of ``valid_transitions``.
    """

    label: object
    index: int
    windows: torch.Tensor
    targets: torch.Tensor
    transitions: tuple
    scaling: tuple = None
    buffer_extras: dict = None
    transition_windows: torch.Tensor = None
    series: tuple = None
    feature_names: tuple = None
    valid_transitions: tuple = None
    valid_transition_windows: torch.Tensor = None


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

        Parameters
        ----------
        build : callable
            ``build()`` returns a new backbone as the estimator's parameters describe it.

        Returns
        -------
        backbone : torch.nn.Module
            The backbone ``f_s`` of the network; by default ``build()``.
        """
        return build()

    def rehearsal_steps(self, quota):
        """How many kept time steps a task needs for ``quota`` rehearsal samples.

        Parameters
        ----------
        quota : int
            Rehearsal samples the task may have (its share of ``rehearsal_size``).

        Returns
        -------
        steps : int
            Kept time steps to ask the reservoir for; by default ``quota``.
        """
        return quota

    def add_task(self, module, index):
        """A new task was registered as ``index`` (its head exists); grow the backbone here.

        Called whenever the estimator meets a new task label, also when a saved model is
        rebuilt before its weights are loaded, so architectural strategies (progressive
        columns) must create the task's parameters here rather than in :meth:`begin_task`.

        Parameters
        ----------
        module : MultiTaskNet
            The estimator's network (:class:`skprospective.nn.MultiTaskNet`).
        index : int
            The new task's position in ``tasks_`` (and of its head).
        """

    def begin_task(self, module, task, generator):
        """Before training on ``task`` (a :class:`TaskData`).

        Parameters
        ----------
        module : MultiTaskNet
            The estimator's network (:class:`skprospective.nn.MultiTaskNet`).
        task : TaskData
            The task about to be learned.
        generator : torch.Generator
            The estimator's random generator (seeded by ``random_state``).
        """

    def penalty(self, module):
        """Extra loss term for the current batch, or None.

        Parameters
        ----------
        module : MultiTaskNet
            The estimator's network (:class:`skprospective.nn.MultiTaskNet`).

        Returns
        -------
        penalty : Tensor or None
            A scalar added to the batch loss; None adds nothing.
        """
        return None

    def on_gradients(self, module):
        """Adjust ``.grad`` of the parameters after backward (e.g. a projection).

        Parameters
        ----------
        module : MultiTaskNet
            The estimator's network (:class:`skprospective.nn.MultiTaskNet`).
        """

    def on_step(self, module):
        """After each optimiser step.

        Parameters
        ----------
        module : MultiTaskNet
            The estimator's network (:class:`skprospective.nn.MultiTaskNet`).
        """

    def on_epoch_end(self, module, epoch):
        """After each training epoch of a run (``epoch`` counts from 1 in every run).

        Parameters
        ----------
        module : MultiTaskNet
            The estimator's network (:class:`skprospective.nn.MultiTaskNet`).
        epoch : int
            The epoch that just ended.
        """

    def on_weights_restored(self, module, epoch):
        """Early stopping restored the weights of the end of ``epoch`` (the best one).

        Strategies that accumulate something along the optimiser's path (SI) undo what
        they gathered after that epoch, so it matches the parameters that are kept.

        Parameters
        ----------
        module : MultiTaskNet
            The estimator's network (:class:`skprospective.nn.MultiTaskNet`).
        epoch : int
            The epoch whose weights were restored.
        """

    def end_task(self, module, task, train, generator):
        """After training on ``task``; ``train`` trains a module with the project's loop.

        Parameters
        ----------
        module : MultiTaskNet
            The estimator's network (:class:`skprospective.nn.MultiTaskNet`).
        task : TaskData
            The task just learned.
        train : callable
            Trains another module (e.g. a dynamics model) with the estimator's skorch
            loop and settings.
        generator : torch.Generator
            The estimator's random generator.
        """

    def rehearsal(self, module, task_index, items, quota, generator):
        """Rehearsal samples of one task built from its kept steps.

        Parameters
        ----------
        module : MultiTaskNet
            The estimator's network (:class:`skprospective.nn.MultiTaskNet`).
        task_index : int
            Position of the task in ``tasks_``.
        items : skprospective.rehearsal.RehearsalItems
            The task's kept time steps, lowest reservoir priority first.
        quota : int
            How many rehearsal samples the task may have.
        generator : torch.Generator
            The estimator's random generator.

        Returns
        -------
        windows : Tensor of shape (m, window, n_features)
        targets : Tensor of shape (m, n_outputs)
        """
        return _originals(items, quota)

    def state_dict(self):
        """Tensors and plain values that restore the fitted state (for ``save_model``).

        Returns
        -------
        state : dict
            Only tensors and plain Python values, so ``torch.load(weights_only=True)``
            can read it back.
        """
        return {}

    def load_state_dict(self, state, module):
        """Inverse of :meth:`state_dict` (after :meth:`initialize`).

        Parameters
        ----------
        state : dict
            What :meth:`state_dict` returned.
        module : MultiTaskNet
            The estimator's network (:class:`skprospective.nn.MultiTaskNet`).
        """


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

    Parameters
    ----------
    module : torch.nn.Module
        The network whose parameters are penalised.
    importance : dict of str to Tensor
        Per-parameter weights (EWC's Fisher, SI's Ω), by parameter name.
    anchor : dict of str to Tensor
        The parameters to stay close to, by name.

    Returns
    -------
    penalty : Tensor or float
        The sum (0.0 when no parameter has an importance).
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
