"""The accuracy benchmark's seed-splitting estimators hold exactly the part they say fixed:
the initial weights, or the training order (batch order and reservoir sampling)."""

import numpy as np
import pytest
import torch
from sklearn.base import clone

from skprospective import SeedEnsembleRegressor, TaskIncrementalRegressor
from tests.benchmarks.helpers import load_script
from tests.helpers import learn

#: lr this small leaves the weights at their initial values to ~1e-9, so after fitting
#: they still show the initialisation, and the rehearsal samples show the order stream.
FROZEN = dict(window=8, max_epochs=2, min_steps=0, batch_size=64, lr=1e-12,
              rehearsal_size=40, recognizer=None)


@pytest.fixture(scope="module")
def script():
    return load_script("accuracy")


def _fitted(cls, seed, gait):
    return learn(cls(strategy="replay", random_state=seed, **FROZEN), gait)


def _weights(est, part=""):
    return torch.cat([p.detach().ravel() for name, p in est.module_.named_parameters()
                      if name.startswith(part)]).numpy()


def _rehearsal(est):
    return np.concatenate([w.numpy().ravel() for w, _ in est.rehearsal_samples_.values()])


def _same(a, b):
    return a.shape == b.shape and np.allclose(a, b, rtol=0, atol=1e-6)


@pytest.mark.parametrize("name, backbone_same, heads_same, order_same", [
    ("SplitSeedRegressor", False, False, False),
    ("InitFixedRegressor", True, True, False),
    ("BackboneFixedRegressor", True, False, False),
    ("HeadsFixedRegressor", False, True, False),
    ("OrderFixedRegressor", False, False, True),
])
def test_each_class_holds_only_its_part(script, gait, name, backbone_same, heads_same,
                                        order_same):
    cls = getattr(script, name)
    first, second = _fitted(cls, 0, gait), _fitted(cls, 1, gait)
    assert len(first.tasks_) == 3
    assert _same(_weights(first, "backbone"), _weights(second, "backbone")) == backbone_same
    assert _same(_weights(first, "heads"), _weights(second, "heads")) == heads_same
    assert _same(_rehearsal(first), _rehearsal(second)) == order_same


def test_the_split_is_deterministic_and_survives_clone(script, gait):
    est = script.InitFixedRegressor(strategy="replay", random_state=3, **FROZEN)
    copy = clone(est)
    assert type(copy) is script.InitFixedRegressor and set(copy.fixed) == {"backbone", "heads"}
    X = gait[0][:100]
    a = learn(est, gait).predict(X, task=est.tasks_[0])
    b = learn(copy, gait).predict(X, task=copy.tasks_[0])
    np.testing.assert_array_equal(a, b)


def test_variants_name_their_class(script):
    assert isinstance(script.continual_model("replay", "new0+init_fixed"),
                      script.InitFixedRegressor)
    assert isinstance(script.continual_model("replay", "new0+order_fixed"),
                      script.OrderFixedRegressor)
    plain = script.continual_model("replay", "new0+cosine")
    assert type(plain) is TaskIncrementalRegressor and plain.lr_schedule == "cosine"


def test_the_zero_output_prototype_starts_every_head_at_the_mean(script, gait):
    est = _fitted(script.ZeroOutputRegressor, 0, gait)
    assert len(est.module_.heads) == 3
    for head in est.module_.heads.requires_grad_(False):  # lr ~0: still where they started
        last = head.net[-1]
        assert float(last.weight.abs().max()) < 1e-6 and float(last.bias.abs().max()) < 1e-6
        assert float(head.net[0].weight.abs().max()) > 0.01  # the hidden layer is random


def test_the_ensemble_variants_are_seed_ensembles_of_three(script):
    """Their averaging is tested with the estimator (tests/estimators/test_ensemble.py)."""
    for variant, min_steps in (("new0+ensemble3", 0), ("new1+ensemble3", "auto")):
        model = script.continual_model("replay", variant)
        assert isinstance(model, SeedEnsembleRegressor) and model.n_members == 3
        assert model.estimator.min_steps == min_steps and model.estimator.recognizer is None


def test_the_earlier_defaults_are_spelled_out(script):
    """"new" follows the estimator's defaults; "new1", "new0" and "old" keep the earlier
    ones whatever the defaults become."""
    default = TaskIncrementalRegressor().get_params()
    new = script.continual_model("replay", "new").get_params()
    assert all(new[k] == default[k] for k in ("weight_decay", "min_steps", "rehearsal_pool"))
    for variant in ("new1", "new0", "old", "new0+cosine", "new1+ensemble3"):
        model = script.continual_model("replay", variant)
        estimator = getattr(model, "estimator", model)
        assert estimator.weight_decay == 0.0, variant
    assert script.continual_model("replay", "new1").min_steps == "auto"
    assert script.continual_model("replay", "new0").min_steps == 0
