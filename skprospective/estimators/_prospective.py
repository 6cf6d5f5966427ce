"""ProspectiveRehearsalRegressor: the paper's multitask prospective rehearsal."""

from numbers import Integral, Real

from sklearn.utils._param_validation import HasMethods, Interval, StrOptions

from ..strategies import Prospective
from ._task_incremental import TaskIncrementalRegressor


class ProspectiveRehearsalRegressor(TaskIncrementalRegressor):
    """Multitask prospective rehearsal (Dey et al., TMLR 2025).

    A :class:`TaskIncrementalRegressor` with ``strategy="prospective"``: after each
    task a dynamics model ``g_t(x_k, y_k) -> x_{k+1}`` is fitted on the task's
    training data, and the rehearsal buffer holds, for each kept validation step,
    the original window and the window that the network's own prediction would
    lead to, ``x̂_k = g_t(x_{k-1}, f(window ending at k-1))``. Originals and
    imagined windows share ``rehearsal_size``.

    Parameters
    ----------
    dynamics_hidden : int, default=64
        Hidden width of each dynamics model ``g_t``.
    dynamics_epochs : int, default=30
        Training epochs of each ``g_t`` (Adam, early stopping on its loss).
    dynamics_lr : float, default=1e-3
    imagined_fraction : float, default=0.5
        Share of each task's rehearsal quota given to imagined windows.
    horizon : int, default=1
        Imagined steps per rehearsal window. The paper's method is 1; H > 1 rolls
        ``g_t`` forward H steps on the network's own predictions and rehearses the
        window ending at ``x̂_{k+H-1}`` with the true ``y_{k+H-1}``.
    coupling : object, default=None
        A known coupling (e.g. :class:`skprospective.simulation.KinematicCoupling`)
        that replaces the learned ``g_t`` ("physics-informed" imagination); it works
        in raw units on the columns of ``X``. None (the paper) fits ``g_t``.
        A model with a coupling cannot be written by ``save_model``'s safe loader.
    imagination : {"model", "matched_noise"}, default="model"
        ``"matched_noise"`` is the control: rehearse the original windows plus
        Gaussian noise of the same per-feature size as imagined minus original.
    dynamics_history : int, default=1
        Past samples each ``g_t`` sees: 1 is the paper's ``g_t(x_k, y_k)``; ``h > 1``
        gives ``g_t(x_{k-h+1}, ..., x_k, y_k)`` (at most ``window``), for sensors
        whose next reading depends on more than the present state.
    **kwargs
        Every other parameter of :class:`TaskIncrementalRegressor` (``strategy`` is
        fixed to ``"prospective"``; ``strategy_params`` is built from the
        parameters above).

    Attributes
    ----------
    See :class:`TaskIncrementalRegressor`; ``strategy_.dynamics`` maps each task
    index to its fitted dynamics model, ``strategy_.dynamics_sensitivity_`` each
    task label to a :class:`~skprospective.rehearsal.DynamicsSensitivity` (how
    strongly the imagination responds to the joint-angle input).

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import ProspectiveRehearsalRegressor
    >>> t = np.arange(400) / 100
    >>> X = np.c_[np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)]
    >>> y = np.sin(2 * np.pi * t + 0.5)
    >>> est = ProspectiveRehearsalRegressor(window=8, max_epochs=2, dynamics_epochs=2,
    ...                                     random_state=0)
    >>> est = est.partial_fit(X[:200], y[:200], task=0).partial_fit(X[200:], y[200:], task=1)
    >>> sorted(est.strategy_.dynamics)
    [0, 1]
    >>> sensitivity = est.strategy_.dynamics_sensitivity_[1]
    >>> 0.0 <= sensitivity.share <= 1.0
    True
    """

    _parameter_constraints = {
        **{k: v for k, v in TaskIncrementalRegressor._parameter_constraints.items()
           if k not in ("strategy", "strategy_params")},
        "dynamics_hidden": [Interval(Integral, 1, None, closed="left")],
        "dynamics_epochs": [Interval(Integral, 1, None, closed="left")],
        "dynamics_lr": [Interval(Real, 0, None, closed="neither")],
        "imagined_fraction": [Interval(Real, 0, 1, closed="both")],
        "horizon": [Interval(Integral, 1, None, closed="left")],
        "coupling": [HasMethods(["next_sample"]), None],
        "imagination": [StrOptions({"model", "matched_noise"})],
        "dynamics_history": [Interval(Integral, 1, None, closed="left")],
    }

    def __init__(
        self,
        dynamics_hidden=64,
        dynamics_epochs=30,
        dynamics_lr=1e-3,
        imagined_fraction=0.5,
        horizon=1,
        coupling=None,
        imagination="model",
        dynamics_history=1,
        backbone="tcn",
        backbone_params=None,
        head="task",
        head_hidden=32,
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
        self.dynamics_hidden = dynamics_hidden
        self.dynamics_epochs = dynamics_epochs
        self.dynamics_lr = dynamics_lr
        self.imagined_fraction = imagined_fraction
        self.horizon = horizon
        self.coupling = coupling
        self.imagination = imagination
        self.dynamics_history = dynamics_history
        self.backbone = backbone
        self.backbone_params = backbone_params
        self.head = head
        self.head_hidden = head_hidden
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

    def _strategy_spec(self):
        # The strategy's constructor names the parameters this estimator forwards.
        names = Prospective().get_params()
        return "prospective", {name: getattr(self, name) for name in names}
