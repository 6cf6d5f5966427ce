"""GEM: the projection, and that no stored task's gradient points uphill after a step."""

import numpy as np
import pytest
import torch
from scipy.optimize import minimize
from skorch.callbacks import Callback

from skprospective.strategies import GEM, Replay, project_gradient
from tests.helpers import incremental, learn


@pytest.mark.parametrize("k", [1, 2, 4])
@pytest.mark.parametrize("margin", [0.0, 0.5])
def test_projection_satisfies_every_constraint(k, margin):
    rng = np.random.default_rng(k)
    for _ in range(20):
        G = rng.normal(size=(k, 50))
        g = rng.normal(size=50) - 2 * G[0]  # usually violates the first constraint
        g_tilde = project_gradient(g, G, margin)
        scale = np.linalg.norm(G, axis=1) * np.linalg.norm(g_tilde)
        assert (G @ g_tilde >= -1e-9 * scale).all()


@pytest.mark.parametrize("k", [1, 3])
def test_projection_is_the_closest_feasible_gradient(k):
    rng = np.random.default_rng(10 + k)
    G = rng.normal(size=(k, 6))
    g = rng.normal(size=6) - 1.5 * G.sum(axis=0)
    best = minimize(lambda x: 0.5 * np.sum((x - g) ** 2), g, jac=lambda x: x - g,
                    constraints=[{"type": "ineq", "fun": lambda x: G @ x, "jac": lambda x: G}],
                    method="SLSQP", options={"ftol": 1e-12, "maxiter": 500})
    np.testing.assert_allclose(project_gradient(g, G), best.x, atol=1e-6)


def test_a_feasible_gradient_is_left_alone():
    g = np.array([1.0, 2.0])
    np.testing.assert_array_equal(project_gradient(g, np.array([[0.0, 0.0]])), g)


class CheckGEMSteps(Callback):
    """After the strategy's hook: the gradient the optimiser will use, against each memory."""

    def __init__(self, est):
        self.est = est
        self.worst = []
        self.batch_tasks = set()

    def on_batch_begin(self, net, batch=None, training=None, **kwargs):
        if training:
            self.batch_tasks.update(batch[0]["task"].unique().tolist())

    def on_grad_computed(self, net, named_parameters, **kwargs):
        gem = self.est.strategy_
        if not isinstance(gem, GEM) or gem._current is None:
            return
        tasks = [t for t in sorted(gem.memory_) if t != gem._current]
        if not tasks:
            return
        params = [p for p in net.module_.parameters() if p.requires_grad]
        g = torch.cat([p.grad.reshape(-1) for p in params])
        G = gem.reference_gradients(net.module_, params, tasks)
        cosine = (G @ g) / (G.norm(dim=1) * g.norm())
        self.worst.append(float(cosine.min()))


def test_after_each_gem_step_no_stored_task_gradient_points_uphill(gait):
    # The whole memory, so that the check's reference gradients are the ones GEM used.
    est = incremental(strategy=GEM(memory_strength=0.0, memory_batch_size=None),
                      optimizer="sgd", lr=0.05)
    check = CheckGEMSteps(est)
    est.set_params(callbacks=[check])
    learn(est, gait)
    assert len(check.worst) > 0
    assert est.strategy_.n_projected_ > 0  # the constraint was active, not vacuously true
    assert min(check.worst) >= -1e-5


def test_only_the_current_task_is_in_gem_batches(gait):
    """trains_on_rehearsal = False: the memory constrains the step, it is not trained on."""
    est = incremental(strategy=GEM())
    learn(est, gait, n_tasks=1)
    check = CheckGEMSteps(est)
    est.set_params(callbacks=[check])
    learn(est, gait, n_tasks=2, start=1)
    assert check.batch_tasks == {1}
    replay = incremental(strategy=Replay())
    learn(replay, gait, n_tasks=1)
    check = CheckGEMSteps(replay)
    replay.set_params(callbacks=[check])
    learn(replay, gait, n_tasks=2, start=1)
    assert check.batch_tasks == {0, 1}


def test_memory_is_the_replay_buffer_within_its_bound(gait):
    gem = incremental(strategy=GEM(), rehearsal_size=60)
    replay = incremental(strategy=Replay(), rehearsal_size=60)
    for n in (1, 2, 3):
        learn(gem, gait, n_tasks=n, start=n - 1)
        learn(replay, gait, n_tasks=n, start=n - 1)
        sizes = [len(w) for w, _ in gem.strategy_.memory_.values()]
        assert sum(sizes) <= 60 and len(set(sizes)) == 1 and len(sizes) == n
        for i, label in enumerate(gem.tasks_):
            torch.testing.assert_close(gem.strategy_.memory_[i][0],
                                       replay.rehearsal_samples_[label][0])


def test_reference_gradients_leave_the_batch_gradient_untouched(gait):
    est = learn(incremental(strategy=GEM()), gait, n_tasks=2)
    gem, net = est.strategy_, est.module_
    params = [p for p in net.parameters() if p.requires_grad]
    for p in params:
        p.grad = torch.randn_like(p)
    saved = [p.grad.clone() for p in params]
    gem.reference_gradients(net, params, [0, 1])
    for p, g in zip(params, saved):
        assert torch.equal(p.grad, g)
    # A gradient that agrees with every memory is not projected.
    G = gem.reference_gradients(net, params, [0])
    offset = 0
    for p in params:
        p.grad = G[0, offset : offset + p.numel()].view_as(p).clone()
        offset += p.numel()
    saved = [p.grad.clone() for p in params]
    gem._current = 1
    gem.on_gradients(net)
    assert all(torch.equal(p.grad, g) for p, g in zip(params, saved))


def test_singular_gram_matrix_falls_back_to_the_full_problem():
    rng = np.random.default_rng(3)
    row = rng.normal(size=40)
    G = np.stack([row, 2 * row, rng.normal(size=40)])  # two parallel memories
    g = rng.normal(size=40) - 3 * row
    for margin in (0.0, 0.5):
        g_tilde = project_gradient(g, G, margin)
        assert (G @ g_tilde >= -1e-9 * np.linalg.norm(G, axis=1) * np.linalg.norm(g_tilde)).all()
    best = minimize(lambda x: 0.5 * np.sum((x - g) ** 2), g, jac=lambda x: x - g,
                    constraints=[{"type": "ineq", "fun": lambda x: G @ x, "jac": lambda x: G}],
                    method="SLSQP", options={"ftol": 1e-12, "maxiter": 500})
    np.testing.assert_allclose(project_gradient(g, G), best.x, atol=1e-6)


def _count_reference_rows(net):
    seen = []
    handle = net.register_forward_pre_hook(lambda module, args: seen.append(len(args[0])))
    return seen, handle


@pytest.mark.parametrize("size", [5, 1000])
def test_memory_batch_size_draws_that_many_of_each_memory(gait, size):
    est = incremental(strategy=GEM(memory_batch_size=size), rehearsal_size=60)
    learn(est, gait, n_tasks=2)
    gem, net = est.strategy_, est.module_
    params = [p for p in net.parameters() if p.requires_grad]
    seen, handle = _count_reference_rows(net)
    try:
        gem.reference_gradients(net, params, [0, 1])
    finally:
        handle.remove()
    assert seen == [min(size, len(gem.memory_[k][0])) for k in (0, 1)]
    if size >= max(len(w) for w, _ in gem.memory_.values()):  # the whole memory: no sampling
        full = GEM(memory_batch_size=None)
        full.initialize()
        full.memory_ = gem.memory_
        torch.testing.assert_close(gem.reference_gradients(net, params, [0, 1]),
                                   full.reference_gradients(net, params, [0, 1]))


def test_a_sampled_step_respects_the_sampled_memories(gait):
    """With memory_batch_size the constraint holds for the subsets drawn at that step."""
    est = incremental(strategy=GEM(memory_batch_size=7, memory_strength=0.0), rehearsal_size=60)
    learn(est, gait)
    gem, net = est.strategy_, est.module_
    params = [p for p in net.parameters() if p.requires_grad]
    torch.manual_seed(1)
    G = gem.reference_gradients(net, params, [0, 1])
    g = -G.sum(0)  # opposes both memories: must be projected
    offset = 0
    for p in params:
        p.grad = g[offset : offset + p.numel()].view_as(p).clone()
        offset += p.numel()
    gem._current = 2
    before = gem.n_projected_
    torch.manual_seed(1)
    gem.on_gradients(net)
    assert gem.n_projected_ == before + 1
    g_new = torch.cat([p.grad.reshape(-1) for p in params])
    assert (G @ g_new >= -1e-5 * G.norm(dim=1) * g_new.norm()).all()
