"""TaskIncrementalRegressor: a multitask network learned one locomotion task at a time."""

import warnings

from sklearn.base import clone
from sklearn.utils._param_validation import StrOptions

from ..strategies import STRATEGIES, Strategy
from ._base import _BaseTaskIncremental


class TaskIncrementalRegressor(_BaseTaskIncremental):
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
    tasks jointly (multitask learning with validation-set rehearsal), or in
    sequence with ``fit_mode="sequential"``.

    Inputs and targets are standardised inside the estimator with the mean and
    standard deviation of the first training data it sees (the first task's
    training part for :meth:`partial_fit`, all training parts for :meth:`fit`);
    these statistics stay fixed afterwards so that old heads keep their meaning.

    Parameters
    ----------
    strategy : str or Strategy, default="replay"
        Continual-learning strategy: a :class:`~skprospective.strategies.Strategy`
        object such as ``EWC(ewc_lambda=10)`` (the estimator fits a clone of it), or
        the short name of one with its defaults: "none", "replay", "prospective",
        "matched_noise", "noise", "ewc", "si", "gem" or "pnn" (see
        :mod:`skprospective.strategies`). Searches reach the object's parameters as
        ``strategy__<name>``.
    strategy_params : dict, default=None
        Deprecated: parameters of a strategy given by name. Pass a strategy object
        instead (``strategy=EWC(ewc_lambda=10)``); removed in 0.3.
    %(base_parameters)s
    Attributes
    ----------
    %(base_attributes)s
    See Also
    --------
    ProspectiveRehearsalRegressor : The paper's method with its parameters at the top level.

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import TaskIncrementalRegressor
    >>> from skprospective.strategies import EWC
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
    >>> TaskIncrementalRegressor(strategy=EWC(ewc_lambda=10)).get_params()["strategy__ewc_lambda"]
    10
    """

    _parameter_constraints = {
        **_BaseTaskIncremental._parameter_constraints,
        "strategy": [StrOptions(set(STRATEGIES)), Strategy],
        "strategy_params": [dict, None],
    }

    def __init__(self, strategy="replay", strategy_params=None, **kwargs):
        super().__init__(**kwargs)
        self.strategy = strategy
        self.strategy_params = strategy_params

    def _make_strategy(self):
        if isinstance(self.strategy, str):
            cls = STRATEGIES[self.strategy]
            params = self.strategy_params
            if params is not None:
                warnings.warn(
                    "strategy_params is deprecated and will be removed in skprospective 0.3: "
                    f"pass a strategy object instead, e.g. strategy={cls.__name__}(**params) "
                    "from skprospective.strategies.",
                    FutureWarning, stacklevel=6,
                )
            try:
                strategy = cls(**(params or {}))
            except TypeError as exc:
                raise ValueError(
                    f"Invalid strategy_params for strategy {self.strategy!r}: {exc}"
                ) from None
        else:
            if self.strategy_params is not None:
                raise ValueError(
                    "strategy_params only applies to a strategy given by name; set the "
                    f"parameters on the object instead ({type(self.strategy).__name__}"
                    "(...) or set_params(strategy__<name>=...))."
                )
            strategy = clone(self.strategy)
        strategy._validate_params()
        return strategy.initialize()
