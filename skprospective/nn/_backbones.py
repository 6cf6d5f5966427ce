"""Registry of shared backbones f_s by name, and a factory that builds one."""

from ._lstm import LSTMBackbone
from ._mlp import LinearBackbone, MLPBackbone
from ._tcn import TCNBackbone
from ._transformer import TransformerBackbone

#: Backbone classes by name. All take ``(n_features, window, **size_kwargs)``, map
#: ``(batch, window, n_features)`` float32 windows (oldest row first, last row = present)
#: to ``(batch, out_features)`` and expose ``out_features``.
BACKBONES = {
    "tcn": TCNBackbone,
    "lstm": LSTMBackbone,
    "transformer": TransformerBackbone,
    "mlp": MLPBackbone,
    "linear": LinearBackbone,
}


def get_backbone_class(name):
    """The backbone class registered as ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`BACKBONES`: ``"tcn"``, ``"lstm"``, ``"transformer"``, ``"mlp"``
        or ``"linear"``.

    Returns
    -------
    cls : type
        The backbone's class.

    Raises
    ------
    ValueError
        If ``name`` is not a key of :data:`BACKBONES`; the message lists the valid names.

    Examples
    --------
    >>> get_backbone_class("lstm").__name__
    'LSTMBackbone'
    """
    try:
        return BACKBONES[name]
    except (KeyError, TypeError):
        valid = ", ".join(repr(key) for key in BACKBONES)
        raise ValueError(f"unknown backbone {name!r}; valid backbones are {valid}") from None


def make_backbone(name, n_features, window, **kwargs):
    """Build the backbone ``name`` for windows of ``window`` rows of ``n_features`` channels.

    Parameters
    ----------
    name : {"tcn", "lstm", "transformer", "mlp", "linear"}
    n_features : int
        Sensor channels per time step.
    window : int
        Length of the causal window.
    **kwargs
        Size and regularisation arguments of that backbone's class, e.g. the
        ``kwargs`` returned by :func:`skprospective.nn.size_backbone`.

    Returns
    -------
    torch.nn.Module
        With an ``out_features`` attribute.

    Raises
    ------
    ValueError
        For an unknown ``name``, listing the valid ones.

    Examples
    --------
    >>> import torch
    >>> net = make_backbone("mlp", n_features=3, window=8, hidden=16)
    >>> net(torch.zeros(5, 8, 3)).shape, net.out_features
    (torch.Size([5, 32]), 32)
    """
    return get_backbone_class(name)(n_features, window, **kwargs)


__all__ = ["BACKBONES", "get_backbone_class", "make_backbone"]
