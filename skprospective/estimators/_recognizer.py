"""Training and running the mode recogniser that routes windows to task heads."""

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


def new_recognizer(estimator, kind, n_tasks):
    """An untrained recogniser of ``kind`` for a fitted estimator's shapes (``module.kind``
    set): what :func:`fit_recognizer` trains and what a loaded model's weights go into."""
    if kind == "summary":
        module = SummaryClassifier(estimator.n_features_in_, n_tasks)
    elif kind == "windows":
        module = WindowClassifier(estimator.n_features_in_, estimator.window, n_tasks)
    else:
        module = FeatureClassifier(estimator.module_.backbone.out_features, n_tasks)
    module.kind = kind
    return module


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
    counts = torch.bincount(labels, minlength=n_tasks).double()
    weight = torch.where(counts > 0, counts.sum() / (n_tasks * counts.clamp(min=1)),
                         torch.zeros_like(counts)).float()
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        module = new_recognizer(estimator, kind, n_tasks)
        trained = module
        if kind == "summary":
            # The statistics have no parameters: compute them once, train the linear layer.
            trained, inputs = module.out, {"input": module.fit_scaling(windows)}
        elif kind == "windows":
            inputs = {"windows": windows}
        else:
            inputs = {"features": recognizer_inputs(estimator, module, windows)}
        train_module(trained, inputs, labels, optimizer="adam", lr=1e-3,
                     batch_size=256, max_epochs=estimator.recognizer_epochs, patience=5,
                     criterion=nn.CrossEntropyLoss, criterion_params={"weight": weight},
                     describe="while fitting the mode recogniser")
    return module.eval()


def recognizer_proba(estimator, windows, batch=4096):
    """Task probabilities of scaled windows, ``(n, n_tasks)``."""
    module = estimator.recognizer_
    out = []
    with torch.inference_mode():
        for start in range(0, len(windows), batch):
            part = recognizer_inputs(estimator, module, windows[start:start + batch])
            out.append(torch.softmax(module(part), dim=1))
    return torch.cat(out).numpy().astype(np.float64)
