"""Saving and loading fitted estimators without pickle.

A model file is a ``torch.save`` archive of plain values and tensors only: the
estimator's class name and parameters (a strategy object as its class name and
parameters), its fitted statistics, and the ``state_dict()`` of the network, the
strategy and the rehearsal reservoir. :func:`load_model` reads it with
``torch.load(weights_only=True)``, which refuses to run code from the file, so a model
from an untrusted source cannot execute anything when loaded (it can still predict
badly: validate it before it drives a device).

Format version 2 stores rehearsal windows compactly: the windows kept for a task
overlap, so each task's distinct sample rows are stored once and the windows as int32
indices into them (the reservoir's own ``state_dict`` does the same for its kept
steps). Files of version 1 (every window stored whole) still load. The mode recogniser
is stored as its kind and ``state_dict`` (and a summary recogniser's sub-window
length and span); a file written without it loads without one. A
``SeedEnsembleRegressor`` is stored as its parameters and every member's archive.
"""

import pickle
import warnings

import numpy as np
import torch
from sklearn.utils.validation import check_is_fitted

from ..strategies import STRATEGIES, Strategy
from ._base import SCALING
from ._ensemble import SeedEnsembleRegressor
from ._prospective import ProspectiveRehearsalRegressor
from ._recognizer import new_recognizer
from ._task_incremental import TaskIncrementalRegressor

FORMAT = "skprospective-model"
#: 1: rehearsal windows stored whole; 2: as distinct rows plus indices.
VERSION = 2

ESTIMATORS = {cls.__name__: cls for cls in (TaskIncrementalRegressor,
                                             ProspectiveRehearsalRegressor)}
_STRATEGY_CLASSES = {cls.__name__: cls for cls in STRATEGIES.values()}


def _without_coupling(params, what):
    if params.get("coupling") is not None:
        warnings.warn(f"A coupling object is not saved (only plain values are); {what} is "
                      "reset to None, so later partial_fit calls imagine with learned "
                      "dynamics models.", UserWarning, stacklevel=4)
        params["coupling"] = None
    return params


def _plain_params(estimator):
    params = estimator.get_params(deep=False)
    if params.get("callbacks") is not None:
        warnings.warn("callbacks are not saved with the model; they are reset to None.",
                      UserWarning, stacklevel=3)
        params["callbacks"] = None
    _without_coupling(params, "coupling")
    if not (params.get("random_state") is None or isinstance(params["random_state"], int)):
        warnings.warn("A RandomState instance is not saved; random_state is reset to None.",
                      UserWarning, stacklevel=3)
        params["random_state"] = None
    strategy = params.get("strategy")
    if isinstance(strategy, Strategy):
        name = type(strategy).__name__
        if _STRATEGY_CLASSES.get(name) is not type(strategy):
            raise TypeError(f"save_model supports the strategies of skprospective.strategies, "
                            f"not {name}.")
        params["strategy"] = {"class": name, "params": _without_coupling(
            strategy.get_params(deep=False), "the strategy's coupling")}
    return params


def _restored_params(params):
    # Files from before recognizer_window, recognizer_span, recognizer_classifier and
    # recognizer_clip hold whole-window summary recognisers fitted as logistic
    # regressions, their statistics unlimited.
    params = {"recognizer_window": None, "recognizer_span": None,
              "recognizer_classifier": "logistic", "recognizer_clip": None, **params}
    strategy = params.get("strategy")
    if isinstance(strategy, dict):
        params = {**params, "strategy": _known_class(
            strategy["class"], _STRATEGY_CLASSES, "strategy")(**strategy["params"])}
    return params


def fitted_state(estimator):
    """Plain values and tensors that restore a fitted estimator (see :func:`save_model`)."""
    check_is_fitted(estimator)
    state = {
        "tasks": list(estimator.tasks_),
        "n_features_in": estimator.n_features_in_,
        "n_outputs": estimator.n_outputs_,
        "y_1d": estimator._y_1d,
        "n_runs": len(estimator.history_),
        "scaling": [torch.as_tensor(np.asarray(getattr(estimator, k), dtype=np.float64))
                    for k in SCALING],
        "module": estimator.module_.state_dict(),
        "strategy": estimator.strategy_.state_dict(),
        "buffer": None if estimator.buffer_ is None else estimator.buffer_.state_dict(),
        "rehearsal": {
            "labels": list(estimator.rehearsal_samples_),
            "samples": [[_pack(part) for part in v]
                        for v in estimator.rehearsal_samples_.values()],
        },
    }
    recognizer = getattr(estimator, "recognizer_", None)
    if recognizer is not None:
        state["recognizer"] = {"kind": str(recognizer.kind),
                               "module": recognizer.state_dict()}
        for name in ("length", "span"):
            if getattr(recognizer, name, None) is not None:
                state["recognizer"][name] = int(getattr(recognizer, name))
        if getattr(recognizer, "clip", None) is not None:
            state["recognizer"]["clip"] = float(recognizer.clip)
    if hasattr(estimator, "feature_names_in_"):
        state["feature_names_in"] = [str(f) for f in estimator.feature_names_in_]
    return state


def _restored_recognizer(estimator, saved):
    """The recogniser module of :func:`fitted_state`, rebuilt to its saved shapes."""
    if saved is None:
        return None
    # A file without "length" or "span" was written by a recogniser that reads the whole
    # window (or by a network); one without "clip", by one that does not limit its
    # statistics.
    module = new_recognizer(estimator, saved["kind"], len(estimator.tasks_),
                            length=saved.get("length"), span=saved.get("span"),
                            clip=saved.get("clip"))
    module.load_state_dict(saved["module"])
    return module.eval()


def _pack(part):
    """A rehearsal windows tensor ``(m, window, n_features)`` as its distinct rows plus
    int32 indices (exact: rows are compared bit for bit); other parts unchanged."""
    if not (isinstance(part, torch.Tensor) and part.ndim == 3 and part.is_floating_point()
            and part.numel()):
        return part
    # The same packing as TaskBalancedReservoir.state_dict (rehearsal.pack_rows), kept
    # here: a subpackage's private helpers are not imported across subpackages.
    flat = part.detach().cpu().contiguous().reshape(-1, part.shape[-1]).numpy()
    keys = flat.view(np.dtype((np.void, flat.dtype.itemsize * flat.shape[1]))).ravel()
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")  # rows in order of first appearance
    rank = np.empty(len(order), dtype=np.int32)
    rank[order] = np.arange(len(order), dtype=np.int32)
    index = rank[inverse.ravel()].reshape(part.shape[:-1])
    return {"rows": torch.as_tensor(flat[first[order]]), "index": torch.as_tensor(index)}


def _unpack(part):
    if isinstance(part, dict):  # written by _pack (format 2)
        return part["rows"][part["index"].long()]
    return part


def restore_fitted_state(estimator, state):
    """Make an unfitted ``estimator`` the fitted one :func:`fitted_state` described."""
    estimator.n_features_in_ = state["n_features_in"]
    if "feature_names_in" in state:
        estimator.feature_names_in_ = np.asarray(state["feature_names_in"], dtype=object)
    estimator.n_outputs_ = state["n_outputs"]
    estimator._y_1d = state["y_1d"]
    scaling = [t.numpy() for t in state["scaling"]]
    estimator._initialize(None, None, estimator._seed(), scaling=scaling)
    for label in state["tasks"]:
        estimator._task_index(label)
    estimator.module_.load_state_dict(state["module"])
    estimator.module_.eval()
    estimator.strategy_.load_state_dict(state["strategy"], estimator.module_)
    if state["buffer"] is not None:
        estimator.buffer_.load_state_dict(state["buffer"])
    estimator.rehearsal_samples_ = {
        label: tuple(_unpack(part) for part in v)
        for label, v in zip(state["rehearsal"]["labels"], state["rehearsal"]["samples"])
    }
    estimator.recognizer_ = _restored_recognizer(estimator, state.get("recognizer"))
    estimator.history_ = [None] * state["n_runs"]
    return estimator


def save_model(estimator, path):
    """Write a fitted estimator to ``path`` (a single file, no pickled code).

    Parameters
    ----------
    estimator : TaskIncrementalRegressor, ProspectiveRehearsalRegressor or \
            SeedEnsembleRegressor
        Fitted (a seed ensemble is saved with every member).
    path : str or path-like
        Where to write the file.

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> from skprospective import TaskIncrementalRegressor, save_model, load_model
    >>> X = np.random.default_rng(0).normal(size=(100, 3)); y = X[:, 0]
    >>> est = TaskIncrementalRegressor(window=4, max_epochs=1, random_state=0).fit(X, y)
    >>> path = os.path.join(tempfile.mkdtemp(), "model.pt")
    >>> save_model(est, path)
    >>> bool(np.allclose(load_model(path).predict(X), est.predict(X)))
    True
    """
    torch.save({"format": FORMAT, "version": VERSION, **_archive(estimator)}, path)


def _archive(estimator):
    """The class name, plain parameters and fitted state of ``estimator`` (a seed
    ensemble: its parameters and every member's archive)."""
    if type(estimator) is SeedEnsembleRegressor:
        check_is_fitted(estimator)
        params = _plain_params(estimator)  # n_members, random_state, n_jobs, estimator
        base = params["estimator"]
        params["estimator"] = None if base is None else {
            "class": _checked_name(base), "params": _plain_params(base)}
        return {"class": type(estimator).__name__, "params": params,
                "state": {"members": [_archive(m) for m in estimator.members_]}}
    return {"class": _checked_name(estimator), "params": _plain_params(estimator),
            "state": fitted_state(estimator)}


def _checked_name(estimator):
    name = type(estimator).__name__
    if ESTIMATORS.get(name) is not type(estimator):
        raise TypeError(f"save_model supports {sorted(ESTIMATORS)} and "
                        f"SeedEnsembleRegressor of them, not {name}.")
    return name


class _UnknownClassError(ValueError):
    """A file names an estimator or strategy class that this version does not know."""


def _known_class(name, classes, what):
    """``classes[name]``; a name this version does not know (a file from a newer or a
    foreign version) is an :class:`_UnknownClassError` that names what it knows."""
    if name not in classes:
        raise _UnknownClassError(f"the file holds a {what} {name!r} that this version of "
                                 f"skprospective does not know (it knows {sorted(classes)}).")
    return classes[name]


def _restored(archive):
    """The fitted estimator of an :func:`_archive`."""
    if archive["class"] == SeedEnsembleRegressor.__name__:
        params = dict(archive["params"])
        base = params.pop("estimator")
        if base is not None:
            base = _known_class(base["class"], ESTIMATORS, "estimator")(
                **_restored_params(base["params"]))
        ensemble = SeedEnsembleRegressor(estimator=base, **params)
        ensemble._commit([_restored(member) for member in archive["state"]["members"]])
        return ensemble
    estimator = _known_class(archive["class"], ESTIMATORS, "estimator")(
        **_restored_params(archive["params"]))
    return restore_fitted_state(estimator, archive["state"])


def load_model(path):
    """Read an estimator written by :func:`save_model`.

    Parameters
    ----------
    path : str or path-like
        A file written by :func:`save_model`.

    Returns
    -------
    estimator : TaskIncrementalRegressor, ProspectiveRehearsalRegressor or \
            SeedEnsembleRegressor
        Fitted; predictions equal those of the saved estimator. ``partial_fit``
        can continue learning new tasks.

    Examples
    --------
    See :func:`save_model`.
    """
    archive = _read(path)
    if not isinstance(archive, dict) or archive.get("format") != FORMAT:
        raise ValueError(f"{path} is not an skprospective model file.")
    if archive["version"] > VERSION:
        raise ValueError(
            f"{path} was written by a newer skprospective (format {archive['version']})."
        )
    try:
        return _restored(archive)
    except _UnknownClassError as error:
        raise ValueError(f"{path} cannot be loaded: {error}") from None


def _read(path):
    """``torch.load(path, weights_only=True)``, with one clear error for other files.

    A file that is not a ``torch.save`` archive of plain values and tensors raises
    ``ValueError`` saying so; torch's own message (which suggests loading without
    ``weights_only``, i.e. running the file's code) is never passed on. A missing or
    unreadable file raises the ``OSError``.
    """
    try:
        return torch.load(path, weights_only=True)
    except OSError:
        raise
    except pickle.UnpicklingError as error:
        if "weights only load failed" in str(error).lower():
            reason = ("it holds Python objects other than plain values and tensors, which "
                      "load_model refuses to unpickle")
        else:
            reason = "it is not a torch.save archive"
    except RuntimeError as error:
        reason = ("it is a TorchScript file" if "torchscript" in str(error).lower()
                  else "it is not a torch.save archive")
    except Exception:  # truncated or foreign bytes: EOFError, KeyError, zip errors...
        reason = "it is not a torch.save archive"
    raise ValueError(f"{path} is not an skprospective model file: {reason}.") from None
