"""EWC: the per-sample Fisher, and a penalty that is zero at the anchor and grows away."""

import numpy as np
import torch

from skprospective.nn import MultiTaskNet, TCNBackbone
from skprospective.strategies import EWC, FineTuning, per_sample_fisher
from tests.helpers import incremental, learn


def _net():
    torch.manual_seed(0)
    net = MultiTaskNet(TCNBackbone(3, 8, channels=4, n_blocks=2), n_outputs=2, head_hidden=5)
    net.add_task()
    net.add_task()
    return net.eval()


def test_fisher_is_the_mean_squared_per_sample_score_of_a_gaussian():
    net = _net()
    windows, targets = torch.randn(7, 8, 3), torch.randn(7, 2)
    fisher = per_sample_fisher(net, windows, targets, task_index=1, batch_size=3)
    expected = {n: torch.zeros_like(p) for n, p in net.named_parameters()}
    for i in range(len(windows)):
        out = net(windows[i : i + 1], torch.tensor([1]))
        loss = 0.5 * ((out - targets[i : i + 1]) ** 2).sum()
        grads = torch.autograd.grad(loss, list(net.parameters()), allow_unused=True)
        for (n, _), g in zip(net.named_parameters(), grads):
            if g is not None:
                expected[n] += g**2 / len(windows)
    assert set(fisher) == set(expected)
    for n in fisher:
        torch.testing.assert_close(fisher[n], expected[n], rtol=1e-4, atol=1e-7)
    # Task 0's head is not used by task 1's samples.
    assert float(fisher["heads.0.net.0.weight"].abs().sum()) == 0.0


def test_penalty_is_zero_at_the_anchor_and_grows_quadratically_away(gait):
    est = learn(incremental(strategy=EWC()), gait, n_tasks=1)
    ewc, net = est.strategy_, est.module_
    assert float(ewc.penalty(net).detach()) == 0.0
    direction = {n: torch.randn_like(p) for n, p in net.named_parameters()}
    values = []
    for step in (0.01, 0.02, 0.04):
        with torch.no_grad():
            for n, p in net.named_parameters():
                p.copy_(ewc.anchor_[n] + step * direction[n])
        values.append(float(ewc.penalty(net).detach()))
    assert 0 < values[0] < values[1] < values[2]
    np.testing.assert_allclose(values[1] / values[0], 4.0, rtol=1e-4)
    np.testing.assert_allclose(values[2] / values[1], 4.0, rtol=1e-4)
    expected = 0.5 * ewc.ewc_lambda * sum(
        float((ewc.fisher_[n] * (0.04 * direction[n]) ** 2).sum()) for n in ewc.fisher_
    )
    np.testing.assert_allclose(values[2], expected, rtol=1e-5)


def test_fisher_accumulates_online_and_the_anchor_moves_to_the_latest_task(gait):
    est = incremental(strategy=EWC(decay=0.5))
    learn(est, gait, n_tasks=1)
    first = {n: f.clone() for n, f in est.strategy_.fisher_.items()}
    ewc = learn(est, gait, n_tasks=2, start=1).strategy_
    # The new head is penalised from now on; old parameters carry decay * F_1 + F_2 >= decay * F_1.
    assert "heads.1.net.0.weight" in ewc.fisher_ and "heads.1.net.0.weight" not in first
    for n, f in first.items():
        assert bool((ewc.fisher_[n] >= 0.5 * f - 1e-12).all())
    for n, p in est.module_.named_parameters():
        torch.testing.assert_close(ewc.anchor_[n], p.detach())
    assert float(ewc.penalty(est.module_).detach()) == 0.0


def test_a_large_lambda_holds_the_parameters_near_the_anchor(gait):
    def drift(strategy):
        # weight_decay=0: the penalty alone holds the parameters (decay pulls them to 0).
        est = incremental(strategy=strategy, optimizer="sgd", lr=0.01, max_epochs=5,
                          weight_decay=0.0)
        learn(est, gait, n_tasks=1)
        before = {n: p.detach().clone() for n, p in est.module_.backbone.named_parameters()}
        learn(est, gait, n_tasks=2, start=1)
        return sum(float(((p.detach() - before[n]) ** 2).sum())
                   for n, p in est.module_.backbone.named_parameters())

    assert drift(EWC(ewc_lambda=1e4)) < 0.5 * drift(FineTuning())


def test_fisher_subsampling_uses_the_estimator_generator(gait):
    a = learn(incremental(strategy=EWC(fisher_samples=20)), gait, n_tasks=1)
    b = learn(incremental(strategy=EWC(fisher_samples=20)), gait, n_tasks=1)
    for n in a.strategy_.fisher_:
        torch.testing.assert_close(a.strategy_.fisher_[n], b.strategy_.fisher_[n])
