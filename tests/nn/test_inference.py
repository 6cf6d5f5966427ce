"""InferenceModule: raw windows -> raw angles, equal to predict, traceable, detached."""

import numpy as np
import pytest
import torch

from skprospective.nn import InferenceModule, MultiTaskNet, TCNBackbone
from skprospective.preprocessing import causal_windows
from tests.helpers import incremental, learn


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # torch.jit.trace
def test_inference_module_matches_predict_and_traces(gait):
    X = gait[0]
    est = learn(incremental(), gait)
    label = est.tasks_[2]
    module = est.inference_module(label)
    assert isinstance(module, InferenceModule) and not module.training
    windows = torch.as_tensor(causal_windows(X, est.window), dtype=torch.float32)
    with torch.inference_mode():
        eager = module(windows).numpy().ravel()
    traced = torch.jit.trace(module, windows[:1])
    with torch.inference_mode():
        np.testing.assert_allclose(traced(windows).numpy().ravel(), eager, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(eager, est.predict(X, task=label), rtol=1e-5, atol=1e-4)


def test_the_module_is_a_copy_of_the_fitted_network(gait):
    X = gait[0]
    est = learn(incremental(), gait, n_tasks=2)
    module = est.inference_module(est.tasks_[0])
    windows = torch.as_tensor(causal_windows(X[:50], est.window), dtype=torch.float32)
    with torch.no_grad():
        before = module(windows).clone()
        for p in est.module_.parameters():
            p.mul_(0.0)  # the estimator changes afterwards ...
        torch.testing.assert_close(module(windows), before, rtol=0, atol=0)  # ... not the module


def test_scaling_is_folded_around_the_network():
    torch.manual_seed(0)
    net = MultiTaskNet(TCNBackbone(2, 8, channels=4), n_outputs=2)
    net.add_task()
    net.add_task()
    net.eval()
    x_mean, x_scale = np.array([1.0, -2.0]), np.array([2.0, 0.5])
    y_mean, y_scale = np.array([10.0, -5.0]), np.array([3.0, 0.1])
    module = InferenceModule(net, 1, x_mean, x_scale, y_mean, y_scale).eval()
    raw = torch.randn(5, 8, 2) * 3
    scaled = (raw - torch.as_tensor(x_mean, dtype=torch.float32)) / torch.as_tensor(
        x_scale, dtype=torch.float32)
    with torch.no_grad():
        expected = net(scaled, torch.ones(5, dtype=torch.long)) * torch.as_tensor(
            y_scale, dtype=torch.float32) + torch.as_tensor(y_mean, dtype=torch.float32)
        torch.testing.assert_close(module(raw), expected)
        other = InferenceModule(net, 0, x_mean, x_scale, y_mean, y_scale).eval()
        assert not torch.allclose(other(raw), module(raw))  # the task picks the head


def test_unknown_task_is_refused(gait):
    est = learn(incremental(), gait, n_tasks=1)
    with pytest.raises(ValueError, match="Unknown task"):
        est.inference_module("stairs")
