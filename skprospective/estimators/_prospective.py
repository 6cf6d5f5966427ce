"""ProspectiveRehearsalRegressor: the paper's multitask prospective rehearsal."""

import inspect

from ..strategies import Prospective
from ._base import _BaseTaskIncremental


class ProspectiveRehearsalRegressor(_BaseTaskIncremental):
    """Multitask prospective rehearsal (Dey et al., TMLR 2025).

    A task-incremental regressor trained with the
    :class:`~skprospective.strategies.Prospective` strategy, whose parameters are this
    estimator's own: after each task a dynamics model ``g_t(x_k, y_k) -> x_{k+1}`` is
    fitted on the task's training data, and the rehearsal buffer holds, for each kept
    validation step, the original window and the window that the network's own
    prediction would lead to, ``x̂_k = g_t(x_{k-1}, f(window ending at k-1))``.
    Originals and imagined windows share ``rehearsal_size``. It is
    ``TaskIncrementalRegressor(strategy=Prospective(...))`` with the strategy's
    parameters at the top level.

    Parameters
    ----------
    %(strategy_parameters)s
    %(base_parameters)s
    Attributes
    ----------
    %(base_attributes)s
    See Also
    --------
    TaskIncrementalRegressor : Any strategy, e.g. ``strategy=MatchedNoise()``, the control.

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
    >>> sorted(est.strategy_.dynamics_)
    [0, 1]
    >>> sensitivity = est.strategy_.dynamics_sensitivity_[1]
    >>> 0.0 <= sensitivity.share <= 1.0
    True
    """

    _parameter_constraints = {
        **_BaseTaskIncremental._parameter_constraints,
        **Prospective._parameter_constraints,
    }

    _strategy_class = Prospective

    def __init__(self, **params):
        # The strategy's constructor parameters are this estimator's own: declared,
        # defaulted, documented and constrained once, in Prospective.
        for name, parameter in inspect.signature(Prospective).parameters.items():
            setattr(self, name, params.pop(name, parameter.default))
        super().__init__(**params)

    @classmethod
    def _get_test_params(cls, parameter_set="default"):
        return {**super()._get_test_params(parameter_set), **Prospective._get_test_params()}

    def _make_strategy(self):
        # Validated as this estimator's own parameters (the same constraints).
        names = Prospective._get_param_names()
        return Prospective(**{name: getattr(self, name) for name in names}).initialize()
