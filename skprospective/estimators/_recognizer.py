"""Training and running the mode recogniser that routes windows to task heads."""

import warnings

import numpy as np
import torch
from torch import nn

from ..nn import FeatureClassifier, SummaryClassifier, WindowClassifier
from ._engine import train_module

#: Task labels with a meaning of their own in ``predict(task=...)``.
RESERVED_TASKS = ("auto", "soft")


def recognizer_kind(estimator):
    """The recogniser an estimator trains now, or None when it needs none."""
    kind = estimator.recognizer
    if kind is None or estimator.head == "shared" or len(estimator.tasks_) < 2:
        return None
    if kind == "features" and estimator.module_.task_aware_backbone:
        return "windows"  # a task-aware backbone (PNN) has no task-free features
    return kind


def recognizer_inputs(estimator, module, windows):
    """What ``module`` reads: frozen backbone features, or the windows themselves."""
    if module.reads_windows:
        return windows
    with torch.inference_mode():
        return estimator.module_.features(windows).clone()


def summary_span(estimator):
    """Newest samples of each window its summary recogniser reads (None: the window)."""
    span = estimator.recognizer_span
    return None if span is None or span >= estimator.window else int(span)


def summary_length(estimator):
    """Sub-window length of the estimator's summary recogniser (None: one summary of the
    whole window, or of the whole span)."""
    reads = summary_span(estimator) or estimator.window
    length = estimator.recognizer_window
    if length == "auto":  # half of what the recogniser reads
        length = reads // 2 if reads >= 4 else None
    return None if length is None or length >= reads else int(length)


def new_recognizer(estimator, kind, n_tasks, length=None, span=None, clip=None):
    """An untrained recogniser of ``kind`` for a fitted estimator's shapes (``module.kind``
    set): what :func:`fit_recognizer` trains and what a loaded model's weights go into.
    ``length``, ``span``: a summary recogniser's sub-window and the newest samples it
    reads (None: the whole window); ``clip``: the limit of its standardised statistics
    (None: none)."""
    if kind == "summary":
        module = SummaryClassifier(estimator.n_features_in_, n_tasks, length=length,
                                   span=span, clip=clip)
    elif kind == "windows":
        module = WindowClassifier(estimator.n_features_in_, estimator.window, n_tasks)
    else:
        module = FeatureClassifier(estimator.module_.backbone.out_features, n_tasks)
    module.kind = kind
    return module


def class_weights(labels, n_tasks):
    """Inverse-frequency weight of each task (0 for a task without samples), float32."""
    counts = torch.bincount(labels, minlength=n_tasks).double()
    return torch.where(counts > 0, counts.sum() / (n_tasks * counts.clamp(min=1)),
                       torch.zeros_like(counts)).float()


def fit_recognizer(estimator, windows, labels, seed):
    """A new recogniser trained on ``windows`` (scaled) and their task indices.

    Classes are weighted by inverse frequency, so a task with only its rehearsal samples
    counts as much as the task just learned. The torch random stream is forked, so the
    regression of later tasks is the same with or without a recogniser.
    """
    kind = recognizer_kind(estimator)
    if kind is None:
        return None
    n_tasks = len(estimator.tasks_)
    labels = torch.as_tensor(labels, dtype=torch.long)
    weight = class_weights(labels, n_tasks)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        module = new_recognizer(estimator, kind, n_tasks, length=summary_length(estimator),
                                span=summary_span(estimator), clip=estimator.recognizer_clip)
        if kind == "summary":
            # The statistics have no parameters: compute them once and solve the linear
            # classifier in closed form or to its optimum (Adam's 60 epochs stopped far
            # from the logistic regression's).
            inputs = module.fit_scaling(windows).double().numpy()
            if estimator.recognizer_classifier == "lda":
                fit_lda(module.out, inputs, labels.numpy())
            else:
                fit_logistic(module.out, inputs, labels.numpy(), weight.double().numpy())
            return module.eval()
        trained = module
        if kind == "windows":
            inputs = {"windows": windows}
        else:
            inputs = {"features": recognizer_inputs(estimator, module, windows)}
        train_module(trained, inputs, labels, optimizer="adam", lr=1e-3,
                     batch_size=256, max_epochs=estimator.recognizer_epochs, patience=5,
                     criterion=nn.CrossEntropyLoss, criterion_params={"weight": weight},
                     describe="while fitting the mode recogniser")
    return module.eval()


def _set_linear_classifier(layer, inputs, labels, fit):
    """Set a linear ``layer`` to the linear classifier ``fit(inputs, labels)`` returns (a
    fitted scikit-learn model with ``coef_`` and ``intercept_``). Classes absent from
    ``labels`` get a bias that gives them no probability; one class present is certain;
    scikit-learn's binary form (one logit) is split symmetrically over two rows, so the
    softmax of the layer is the model's posterior in every case."""
    present = np.unique(labels)
    coef = np.zeros((layer.out_features, inputs.shape[1]))
    bias = np.full(layer.out_features, -1e4)  # absent classes: probability 0
    if len(present) == 1:
        bias[present] = 0.0
    else:
        model = fit(inputs, labels)
        if len(present) == 2:
            coef[present] = np.vstack([-model.coef_[0], model.coef_[0]]) / 2
            bias[present] = np.array([-model.intercept_[0], model.intercept_[0]]) / 2
        else:
            coef[present], bias[present] = model.coef_, model.intercept_
    with torch.no_grad():
        layer.weight.copy_(torch.as_tensor(coef, dtype=layer.weight.dtype))
        layer.bias.copy_(torch.as_tensor(bias, dtype=layer.bias.dtype))


def fit_logistic(layer, inputs, labels, class_weight, C=1.0):
    """Set a linear ``layer`` to an L2-regularised multinomial logistic regression.

    scikit-learn's lbfgs solver, deterministic and run to convergence; ``C`` is its
    inverse regularisation strength (its default). Classes absent from ``labels`` get a
    bias that gives them no probability. ``benchmarks/recognizer_training/`` compares this
    with the network loop's Adam on the same windows.
    """
    from sklearn.linear_model import LogisticRegression

    def fit(inputs, labels):
        return LogisticRegression(C=C, max_iter=5000).fit(
            inputs, labels, sample_weight=class_weight[labels])

    _set_linear_classifier(layer, inputs, labels, fit)


def fit_lda(layer, inputs, labels):
    """Set a linear ``layer`` to a shrinkage linear discriminant analysis.

    scikit-learn's ``LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto")``: one
    covariance pooled over the classes, shrunk by the Ledoit-Wolf estimate, with equal
    priors (as the logistic regression's inverse-frequency weights, so a task with only
    its rehearsal samples counts as much as the task just learned). Its posterior is the
    softmax of these logits (the logistic of one logit for two classes, split over two
    rows as :func:`fit_logistic` does). Classes absent from ``labels`` get a bias that
    gives them no probability. ``benchmarks/recognizer_training/`` compares it with the
    logistic regression on the same windows.
    """
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis

    def fit(inputs, labels):
        n_classes = len(np.unique(labels))
        model = LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto",
                                           priors=np.full(n_classes, 1 / n_classes))
        with warnings.catch_warnings():
            # A task with one rehearsal sample has a covariance of zero: nothing to warn.
            warnings.filterwarnings("ignore", "Only one sample available", UserWarning)
            return model.fit(inputs, labels)

    _set_linear_classifier(layer, inputs, labels, fit)


def recognizer_proba(estimator, windows, batch=4096):
    """Task probabilities of scaled windows, ``(n, n_tasks)``."""
    module = estimator.recognizer_
    out = []
    with torch.inference_mode():
        for start in range(0, len(windows), batch):
            part = recognizer_inputs(estimator, module, windows[start:start + batch])
            out.append(torch.softmax(module(part), dim=1))
    return torch.cat(out).numpy().astype(np.float64)
