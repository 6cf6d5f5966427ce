"""Parameter counting, and widths that give every backbone about the same parameter budget.

The paper's appendix compares backbones "designed to have approximately the same
number of parameters". :func:`size_backbone` does that matching: it searches one
width parameter per backbone (the others stay fixed) for the count closest to a
target, by default the count of the default TCN.
"""

import inspect

import pandas as pd
import torch

from ._backbones import BACKBONES, get_backbone_class

#: The one size argument searched per backbone; all counts grow monotonically with it.
WIDTH_PARAMETERS = {
    "tcn": "channels",
    "lstm": "hidden_size",
    "transformer": "d_model",
    "mlp": "hidden",
    "linear": "out_features",
}

# Far above any realistic budget; bounds the search if a target is absurd.
_MAX_WIDTH = 1 << 16


def count_parameters(module, trainable_only=False):
    """Number of scalar parameters of ``module`` (buffers are not counted).

    Parameters
    ----------
    module : torch.nn.Module
    trainable_only : bool, default=False
        Count only parameters with ``requires_grad``.

    Returns
    -------
    int

    Examples
    --------
    >>> from torch import nn
    >>> count_parameters(nn.Linear(3, 2))
    8
    """
    return sum(p.numel() for p in module.parameters() if p.requires_grad or not trainable_only)


def _count(name, n_features, window, kwargs):
    # A real CPU module: the meta device would save memory, but its first random init
    # imports torch's Python reference ops (over a second). fork_rng: counting must not
    # shift the caller's seeded stream of initial weights.
    with torch.random.fork_rng(devices=[]), torch.no_grad():
        return count_parameters(get_backbone_class(name)(n_features, window, **kwargs))


def _width_step(name, kwargs):
    """Widths are searched in multiples of this (attention heads must divide d_model)."""
    if name != "transformer":
        return 1
    default = inspect.signature(BACKBONES[name]).parameters["nhead"].default
    return kwargs.get("nhead", default)


def size_backbone(
    name,
    n_features,
    window,
    target_parameters=None,
    reference="tcn",
    backbone_kwargs=None,
    **reference_kwargs,
):
    """Width of backbone ``name`` whose parameter count is closest to a target.

    Parameters
    ----------
    name : {"tcn", "lstm", "transformer", "mlp", "linear"}
    n_features : int
        Sensor channels per time step.
    window : int
        Length of the causal window.
    target_parameters : int or None, default=None
        Parameter budget. ``None`` uses the count of backbone ``reference`` built
        with ``reference_kwargs``.
    reference : str, default="tcn"
        Backbone that sets the budget when ``target_parameters`` is None.
    backbone_kwargs : dict or None, default=None
        Fixed arguments of the sized backbone (e.g. ``{"num_layers": 2}``); must
        not include its width parameter (``skprospective.nn._sizing.WIDTH_PARAMETERS``), which is searched.
    **reference_kwargs
        Arguments of the reference backbone (default: its defaults).

    Returns
    -------
    dict
        ``backbone`` (name), ``kwargs`` (``backbone_kwargs`` plus the chosen width;
        pass them to :func:`~skprospective.nn.make_backbone`),
        ``n_parameters`` (achieved), ``target_parameters`` and ``ratio``
        (achieved / target).

    Notes
    -----
    The search is exact (every count is that of a real module, built on the CPU
    without touching the global torch seed): a bisection on the width, which the
    count grows with, then the closer of the two neighbouring widths. Candidates
    overshoot the target by at most the doubling step, so memory stays a small
    multiple of ``target_parameters`` floats. Transformer widths are multiples of
    ``nhead``. The linear backbone's count is ``(window * n_features + 1) *
    out_features``, so its achievable counts are spaced ``window * n_features + 1``
    apart and it cannot go below one output (then ``ratio > 1``).

    Examples
    --------
    >>> size_backbone("lstm", n_features=12, window=32)["kwargs"]
    {'hidden_size': 59}
    >>> size_backbone("tcn", n_features=12, window=32)["ratio"]
    1.0
    """
    get_backbone_class(name)  # unknown names fail here, with the list of valid ones
    fixed = dict(backbone_kwargs or {})
    width_name = WIDTH_PARAMETERS[name]
    if width_name in fixed:
        raise ValueError(
            f"backbone_kwargs must not set {width_name!r}: it is the width searched for {name!r}"
        )
    if target_parameters is None:
        target_parameters = _count(reference, n_features, window, reference_kwargs)
    if target_parameters <= 0:
        raise ValueError(f"target_parameters must be positive, got {target_parameters}")
    step = _width_step(name, fixed)

    def count(k):
        return _count(name, n_features, window, {**fixed, width_name: k * step})

    # Smallest multiple k with count(k) >= target, by doubling then bisection.
    high = 1
    while count(high) < target_parameters and high * step < _MAX_WIDTH:
        high *= 2
    low = high // 2  # count(low) < target unless high == 1
    while high - low > 1:
        mid = (low + high) // 2
        if count(mid) >= target_parameters:
            high = mid
        else:
            low = mid
    candidates = [k for k in (low, high) if k >= 1]
    best = min(candidates, key=lambda k: (abs(count(k) - target_parameters), k))
    n_parameters = count(best)
    return {
        "backbone": name,
        "kwargs": {**fixed, width_name: best * step},
        "n_parameters": n_parameters,
        "target_parameters": int(target_parameters),
        "ratio": n_parameters / target_parameters,
    }


def backbone_parameter_table(
    n_features,
    window,
    backbones=None,
    target_parameters=None,
    reference="tcn",
    backbone_kwargs=None,
    **reference_kwargs,
):
    """Size every backbone to one budget and tabulate the result.

    Parameters
    ----------
    n_features, window : int
        Window shape.
    backbones : list of str or None, default=None
        Names to size; ``None`` means all of :data:`~skprospective.nn.BACKBONES`.
    target_parameters, reference : int or None, str
        The budget, as in :func:`size_backbone`.
    backbone_kwargs : dict or None, default=None
        Fixed arguments per backbone name, e.g. ``{"lstm": {"num_layers": 2}}``.
    **reference_kwargs : dict
        Arguments of the reference backbone that sets the budget, as in
        :func:`size_backbone`.

    Returns
    -------
    pandas.DataFrame
        One row per backbone: ``backbone``, ``kwargs``, ``n_parameters``,
        ``target_parameters``, ``ratio``.

    Examples
    --------
    >>> table = backbone_parameter_table(n_features=12, window=32)
    >>> list(table["backbone"])
    ['tcn', 'lstm', 'transformer', 'mlp', 'linear']
    >>> bool(table["ratio"].between(0.85, 1.15).all())
    True
    """
    names = list(BACKBONES) if backbones is None else list(backbones)
    per_backbone = backbone_kwargs or {}
    if target_parameters is None:
        target_parameters = _count(reference, n_features, window, reference_kwargs)
    rows = [
        size_backbone(
            name,
            n_features,
            window,
            target_parameters=target_parameters,
            backbone_kwargs=per_backbone.get(name),
        )
        for name in names
    ]
    return pd.DataFrame(
        rows, columns=["backbone", "kwargs", "n_parameters", "target_parameters", "ratio"]
    )


__all__ = ["WIDTH_PARAMETERS", "backbone_parameter_table", "count_parameters", "size_backbone"]
