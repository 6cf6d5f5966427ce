"""SI: the path integral of the task loss, its damped importance, and the penalty."""

import numpy as np
import torch

from skprospective.strategies import SI, FineTuning
from tests.helpers import incremental, learn


class Quadratic(torch.nn.Module):
    """Parameters θ with the task loss ½ Σ a (θ − target)²."""

    def __init__(self):
        super().__init__()
        self.theta = torch.nn.Parameter(torch.tensor([1.0, -2.0, 0.5]))
        self.a = torch.tensor([1.0, 0.1, 3.0])

    def loss(self, target):
        return 0.5 * (self.a * (self.theta - target) ** 2).sum()


def _sgd_task(si, module, target, steps=200, lr=0.01, with_penalty=True):
    """Plain SGD through the hooks in the engine's order; returns Σ −g_task·Δθ by hand."""
    si.begin_task(module, None, None)
    expected = torch.zeros(3)
    for _ in range(steps):
        module.theta.grad = None
        task_loss = module.loss(target)
        (g_task,) = torch.autograd.grad(task_loss, module.theta, retain_graph=True)
        penalty = si.penalty(module) if with_penalty else None
        loss = task_loss if penalty is None else task_loss + penalty
        loss.backward()
        si.on_gradients(module)
        before = module.theta.detach().clone()
        with torch.no_grad():
            module.theta -= lr * module.theta.grad
        si.on_step(module)
        expected += -g_task * (module.theta.detach() - before)
    return expected


def test_path_integral_is_the_task_loss_decrease_and_importance_is_damped():
    module, si = Quadratic(), SI(si_lambda=1.0, xi=0.1).initialize()
    start = module.theta.detach().clone()
    loss_before = 0.5 * module.a * start**2
    expected = _sgd_task(si, module, torch.zeros(3))
    torch.testing.assert_close(si._path["theta"], expected)
    # For small steps the path integral of each parameter is its share of the loss decrease.
    loss_after = 0.5 * module.a * module.theta.detach() ** 2
    torch.testing.assert_close(expected, loss_before - loss_after, rtol=0.02, atol=1e-4)
    si.end_task(module, None, None, None)
    delta = module.theta.detach() - start
    torch.testing.assert_close(si.omega_["theta"], expected.clamp(min=0) / (delta**2 + 0.1))
    torch.testing.assert_close(si.anchor_["theta"], module.theta.detach())


def test_the_penalty_gradient_is_not_counted_as_task_progress():
    module, si = Quadratic(), SI(si_lambda=5.0, xi=0.1).initialize()
    _sgd_task(si, module, torch.zeros(3))
    si.end_task(module, None, None, None)
    omega_first = si.omega_["theta"].clone()
    # Second task pulls towards another optimum, against the penalty.
    expected = _sgd_task(si, module, torch.tensor([2.0, 2.0, 2.0]))
    torch.testing.assert_close(si._path["theta"], expected)
    si.end_task(module, None, None, None)
    assert bool((si.omega_["theta"] >= omega_first).all())


def test_penalty_is_zero_at_the_anchor_and_grows_quadratically_away(gait):
    est = learn(incremental(strategy=SI()), gait, n_tasks=2)
    si, net = est.strategy_, est.module_
    assert all(bool((w >= 0).all()) for w in si.omega_.values())
    assert sum(float(w.sum()) for w in si.omega_.values()) > 0
    assert float(si.penalty(net).detach()) == 0.0
    direction = {n: torch.randn_like(p) for n, p in net.named_parameters()}
    values = []
    for step in (0.01, 0.02):
        with torch.no_grad():
            for n, p in net.named_parameters():
                p.copy_(si.anchor_[n] + step * direction[n])
        values.append(float(si.penalty(net).detach()))
    assert 0 < values[0] < values[1]
    np.testing.assert_allclose(values[1] / values[0], 4.0, rtol=1e-4)


def test_a_large_weight_holds_the_parameters_near_the_anchor(gait):
    def drift(strategy):
        est = incremental(strategy=strategy, optimizer="sgd", lr=0.01, max_epochs=5)
        learn(est, gait, n_tasks=1)
        before = {n: p.detach().clone() for n, p in est.module_.backbone.named_parameters()}
        learn(est, gait, n_tasks=2, start=1)
        return sum(float(((p.detach() - before[n]) ** 2).sum())
                   for n, p in est.module_.backbone.named_parameters())

    assert drift(SI(si_lambda=1e4)) < 0.75 * drift(FineTuning())


def _restored_epoch(history, threshold=1e-4):
    """The epoch skorch's EarlyStopping (relative threshold) keeps: the last improvement."""
    best, bar = None, np.inf
    for row in history:
        if row["valid_loss"] < bar:
            best, bar = row["epoch"], row["valid_loss"] * (1 - threshold)
    return best


def test_path_integral_covers_only_the_steps_early_stopping_keeps(gait):
    X, y, task, sequence = gait
    first = task == task[0]
    fit_args = (X[first], y[first])
    fit_kwargs = {"task": task[0], "sequence": sequence[first]}
    params = {"lr": 0.02, "patience": 2}
    long = incremental(strategy=SI(), **params, max_epochs=30)
    long.partial_fit(*fit_args, **fit_kwargs)
    history = long.history_[0]
    best = _restored_epoch(history)
    assert best < len(history), "the setting must make early stopping restore an epoch"
    short = incremental(strategy=SI(), **params, max_epochs=best)
    short.partial_fit(*fit_args, **fit_kwargs)
    for name, p in short.module_.named_parameters():
        torch.testing.assert_close(dict(long.module_.named_parameters())[name], p)
    assert short.strategy_.omega_.keys() == long.strategy_.omega_.keys()
    for name, omega in short.strategy_.omega_.items():
        torch.testing.assert_close(long.strategy_.omega_[name], omega)
