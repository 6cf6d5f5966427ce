"""Prospective rehearsal: the paper's imagined samples, horizon, known coupling, the
matched-noise control, dynamics models with a history, and g's sensitivity."""

import os
import tempfile

import numpy as np
import pytest
import torch
from sklearn.utils._param_validation import InvalidParameterError

from skprospective import ProspectiveRehearsalRegressor, load_model, save_model
from skprospective.datasets import load_opencap_activities, residual_limb
from skprospective.estimators._task_data import split_tasks
from skprospective.nn import DynamicsEnsemble, DynamicsModel
from skprospective.rehearsal import imagine_next_samples
from skprospective.simulation import KinematicCoupling, StructuredCoupling
from skprospective.strategies import MatchedNoise, Prospective, Replay
from skprospective.strategies._base import _originals
from skprospective.strategies._prospective import rollout_sequences
from tests.helpers import fast_strategy, incremental, learn, prospective

WINDOW = ProspectiveRehearsalRegressor._get_test_params()["window"]
SMALL_TCN = {"channels": 8, "n_blocks": 1}


def coded_recording(n_trials=6, length=70):
    """Feature 0 is the time index, so every recorded sample names its step."""
    rng = np.random.default_rng(0)
    n = n_trials * length
    t = np.arange(n, dtype=float)
    X = np.c_[t, np.sin(t / 7), rng.normal(size=n)]
    y = 0.5 * t + np.cos(t / 5)
    sequence = np.repeat(np.arange(n_trials), length)
    task = np.repeat(["a", "b"], n // 2)
    return X, y, sequence, task


class Recorded:
    """A coupling that returns the recorded next sample: imagination = the recording."""

    memory = 1

    def next_sample(self, x, command, x_next, deviations, position=None):
        return x_next


#: The paper's composition of the rehearsal (the defaults add imagined windows on top of
#: replay's, and only from a g that responds to the angle).
PAPER = {"budget": "shared", "imagine_if": "always"}


def fit(X, y, sequence, task, **params):
    est = prospective(backbone_params=SMALL_TCN, **{**PAPER, **params})
    for label in ("a", "b"):
        rows = task == label
        est.partial_fit(X[rows], y[rows], task=label, sequence=sequence[rows])
    return est


def raw_time(est, scaled):
    return scaled[..., 0] * est.x_scale_[0] + est.x_mean_[0]


def raw_y(est, scaled):
    return scaled[..., 0] * est.y_scale_[0] + est.y_mean_[0]


def test_horizon_one_with_a_learned_g_reproduces_the_papers_imagined_samples():
    X, y, sequence, task = coded_recording()
    est = fit(X, y, sequence, task)
    strategy = est.strategy_
    for label, items in est.buffer_.items.items():
        index = est.tasks_.index(label)
        quota = est.buffer_.quota(label)
        n_original, n_imagined = strategy._split(quota)
        windows, targets = est.rehearsal_samples_[label]
        n_imagined = min(n_imagined, len(items))
        # Algorithm 1: x̂_k = g(x_{k-1}, f(window ending at k-1)) in the window ending at k.
        kept = torch.as_tensor(items.windows[:n_imagined])
        with torch.no_grad():
            previous = kept[:, :-1]
            y_prev = est.module_(previous, torch.full((n_imagined,), index))
            x_hat = strategy.dynamics_[index](previous[:, -1], y_prev)
        expected = torch.cat([previous[:, 1:], x_hat[:, None]], dim=1)
        torch.testing.assert_close(windows[-n_imagined:], expected, rtol=0, atol=0)
        torch.testing.assert_close(
            windows[-n_imagined:],
            imagine_next_samples(est.module_, strategy.dynamics_[index], kept, index),
            rtol=0, atol=0)
        np.testing.assert_array_equal(targets[-n_imagined:].numpy(), items.targets[:n_imagined])
        np.testing.assert_array_equal(windows[:len(windows) - n_imagined].numpy(),
                                      items.windows[:len(windows) - n_imagined, 1:])


@pytest.mark.parametrize("horizon", [1, 4])
def test_imagined_windows_pair_with_the_right_future_targets(horizon):
    X, y, sequence, task = coded_recording()
    est = fit(X, y, sequence, task, horizon=horizon, coupling=Recorded())
    for label, items in est.buffer_.items.items():
        imagined, targets, originals, steps = est.strategy_.imagine(
            est.module_, est.tasks_.index(label), items)
        times = np.rint(raw_time(est, imagined.numpy())).astype(int)
        k = np.rint(raw_time(est, items.windows[:, -1])).astype(int)  # the kept step
        # The window ends at k + steps - 1, steps as far as the trial (and H) allows.
        trial_end = (k // 70 + 1) * 70 - 1
        np.testing.assert_array_equal(steps, np.minimum(horizon, trial_end - k + 1))
        np.testing.assert_array_equal(times[:, -1], k + steps - 1)
        trial_start = (k // 70) * 70
        expected = np.maximum(times[:, -1:] - np.arange(WINDOW)[::-1], trial_start[:, None])
        np.testing.assert_array_equal(times, expected)
        # ... and is paired with the true target of that last step.
        np.testing.assert_allclose(raw_y(est, targets.numpy()), y[times[:, -1]], atol=1e-4)
        torch.testing.assert_close(originals, imagined)  # the recording, here


def test_learned_g_rolls_on_its_own_samples_for_longer_horizons():
    X, y, sequence, task = coded_recording()
    est = fit(X, y, sequence, task, horizon=3)
    items = est.buffer_.items["a"]
    imagined, targets, originals, steps = est.strategy_.imagine(est.module_, 0, items)
    full = steps == 3
    assert full.mean() > 0.8
    # Recorded rows before k stay; the last 3 rows are imagined, not recorded.
    torch.testing.assert_close(imagined[full, :-3], originals[full, :-3], rtol=0, atol=0)
    assert (imagined[full, -3:] != originals[full, -3:]).any(dim=(1, 2)).all()
    k = np.rint(raw_time(est, items.windows[:, -1])).astype(int)
    np.testing.assert_allclose(raw_y(est, targets.numpy())[full], y[k[full] + 2], atol=1e-4)
    np.testing.assert_allclose(raw_time(est, originals[:, -1].numpy()), k + steps - 1, atol=1e-3)


def test_matched_noise_perturbs_only_the_imagined_samples_by_their_size():
    X, y, sequence, task = coded_recording()
    model = fit(X, y, sequence, task, horizon=2)
    noise = incremental(strategy=fast_strategy(MatchedNoise, horizon=2, **PAPER),
                        backbone_params=SMALL_TCN)
    for label in ("a", "b"):
        rows = task == label
        noise.partial_fit(X[rows], y[rows], task=label, sequence=sequence[rows])
    assert type(noise.strategy_) is MatchedNoise
    for label in ("a", "b"):
        w_model, t_model = model.rehearsal_samples_[label]
        w_noise, t_noise = noise.rehearsal_samples_[label]
        assert w_model.shape == w_noise.shape  # same budget
    # Same network and g state, so compare on one estimator's buffer directly: the
    # control gets the fitted Prospective's parameters and dynamics models.
    strategy, items = model.strategy_, model.buffer_.items["a"]
    control = MatchedNoise(**strategy.get_params()).initialize()
    control.load_state_dict(strategy.state_dict(), model.module_)
    imagined, targets, originals, steps = strategy.imagine(model.module_, 0, items)
    windows, rehearsed_targets = control.rehearsal(model.module_, 0, items, 2 * len(items),
                                                   np.random.default_rng(0))
    noisy_windows = windows[len(items):]
    torch.testing.assert_close(rehearsed_targets[len(items):], targets)
    recorded_rows = np.arange(WINDOW)[None, :] < (WINDOW - steps[:, None])
    assert torch.equal(noisy_windows[torch.as_tensor(recorded_rows)],
                       originals[torch.as_tensor(recorded_rows)])
    last = steps == 2
    for row in (-1, -2):
        size = (imagined[last, row] - originals[last, row]).pow(2).mean(0).sqrt()
        drawn = (noisy_windows[last, row] - originals[last, row]).std(0)
        np.testing.assert_allclose(drawn, size, rtol=0.35)
    # ... whereas Prospective itself rehearses the imagined windows.
    own, _ = strategy.rehearsal(model.module_, 0, items, 2 * len(items),
                                np.random.default_rng(0))
    torch.testing.assert_close(own[len(items):], imagined, rtol=0, atol=0)


def test_kinematic_coupling_imagines_only_device_channels():
    gait = residual_limb(load_opencap_activities(tasks="coarse"), sensors="onboard",
                         resample_to=50)
    X, y = gait.data.to_numpy(), gait.target.to_numpy()
    est = incremental(strategy=fast_strategy(Prospective, coupling=KinematicCoupling(gait),
                                             horizon=3),
                      backbone_params=SMALL_TCN)
    for label in ("walking", "squat"):
        rows = gait.task == label
        est.partial_fit(X[rows], y[rows], task=label, sequence=gait.sequence[rows])
    assert est.strategy_.dynamics_ == {}  # no g was fitted
    for sensitivity in est.strategy_.dynamics_sensitivity_.values():
        assert not sensitivity.ignores_angle and sensitivity.max_share > 0.99
    imagined, _, originals, steps = est.strategy_.imagine(est.module_, 0,
                                                          est.buffer_.items["walking"])
    moved = (imagined - originals).abs().amax(dim=(0, 1))
    assert moved[:2].max() < 1e-5  # socket IMU follows the recording
    assert (moved[2:] > 1e-3).all()  # encoder and foot IMU follow f's commands


def test_sensitivity_diagnostic_is_fitted_and_saved():
    X, y, sequence, task = coded_recording()
    est = fit(X, y, sequence, task)
    assert sorted(est.strategy_.dynamics_sensitivity_) == ["a", "b"]
    path = os.path.join(tempfile.mkdtemp(), "model.pt")
    save_model(est, path)
    loaded = load_model(path)
    assert loaded.strategy_.dynamics_sensitivity_ == est.strategy_.dynamics_sensitivity_
    np.testing.assert_allclose(loaded.predict(X, task="a"), est.predict(X, task="a"))


@pytest.mark.parametrize("strategy, match", [
    (Prospective(horizon=0), "horizon"),
    (Prospective(coupling=object()), "next_sample"),
    (Prospective(dynamics_history=0), "dynamics_history"),
    (MatchedNoise(imagined_fraction=1.5), "imagined_fraction"),
])
def test_parameters_are_validated_when_fitting(strategy, match):
    X, y, _, _ = coded_recording(2)
    est = incremental(strategy=strategy)
    with pytest.raises(InvalidParameterError, match=match):
        est.fit(X, y)
    assert not hasattr(est, "module_")


def test_regressor_parameters_are_validated_and_imagination_is_gone():
    X, y, _, _ = coded_recording(2)
    with pytest.raises(InvalidParameterError, match="horizon"):
        ProspectiveRehearsalRegressor(horizon=0).fit(X, y)
    assert MatchedNoise(horizon=3).get_params() == {
        "dynamics_hidden": 64, "dynamics_epochs": 30, "dynamics_lr": 1e-3,
        "imagined_fraction": 0.5, "horizon": 3, "coupling": None, "dynamics_history": 1,
        "n_dynamics": 1, "dynamics_rollout": 1, "max_disagreement": None, "budget": "extra",
        "imagine_if": "responds"}
    # Matched noise is switched on one way only: strategy=MatchedNoise(...).
    assert "imagination" not in Prospective().get_params()
    assert "imagination" not in ProspectiveRehearsalRegressor().get_params()
    with pytest.raises(TypeError, match="imagination"):
        Prospective(imagination="matched_noise")
    with pytest.raises(TypeError, match="imagination"):
        ProspectiveRehearsalRegressor(imagination="matched_noise")


def test_a_loaded_long_horizon_model_keeps_learning():
    X, y, sequence, task = coded_recording()
    first = task == "a"
    est = prospective(backbone_params=SMALL_TCN, horizon=3, **PAPER)
    est.partial_fit(X[first], y[first], task="a", sequence=sequence[first])
    path = os.path.join(tempfile.mkdtemp(), "model.pt")
    save_model(est, path)
    loaded = load_model(path)
    assert loaded.buffer_.items["a"].horizon == 3  # the archive keeps the stored futures
    loaded.partial_fit(X[~first], y[~first], task="b", sequence=sequence[~first])
    assert loaded.buffer_.items["b"].horizon == 3 and loaded.buffer_.items["a"].horizon == 3
    assert {k: len(v[0]) for k, v in loaded.rehearsal_samples_.items()} == {
        k: len(v[0]) for k, v in fit(X, y, sequence, task, horizon=3).rehearsal_samples_.items()}


# ------------------------------------------------ prospective against replay (synthetic gait)


def test_prospective_and_replay_rehearse_the_same_number_of_samples(gait):
    rep = learn(incremental(strategy=Replay()), gait)
    pro = learn(prospective(**PAPER), gait)
    for label in rep.tasks_:
        assert len(rep.rehearsal_samples_[label][0]) == len(pro.rehearsal_samples_[label][0])


def test_prospective_samples_are_imagined_not_copies(gait):
    est = learn(prospective(**PAPER), gait)
    for i, label in enumerate(est.tasks_):
        windows, targets = est.rehearsal_samples_[label]
        half = len(windows) // 2
        originals, imagined = windows[:half], windows[half:]
        # Same time steps: all but the newest sample agree, the newest is g's guess.
        torch.testing.assert_close(originals[:, :-1], imagined[:, :-1])
        assert (originals[:, -1] - imagined[:, -1]).abs().mean() > 1e-3
        torch.testing.assert_close(targets[:half], targets[half:])
        assert i in est.strategy_.dynamics_


def test_imagined_samples_are_rebuilt_with_the_current_model(gait):
    est = learn(prospective(), gait, n_tasks=1)
    label = est.tasks_[0]
    before = est.rehearsal_samples_[label][0].clone()
    learn(est, gait, n_tasks=2, start=1)
    after = est.rehearsal_samples_[label][0]
    half = len(after) // 2
    # Originals are the same steps (a subset after rebalancing); imagined ones changed with f.
    torch.testing.assert_close(after[:half], before[:half])
    n = len(after) - half
    assert not torch.allclose(after[half:], before[len(before) // 2 : len(before) // 2 + n])


def test_prospective_rehearses_from_the_whole_task_when_asked(gait):
    est = learn(prospective(rehearsal_pool="all", **PAPER), gait)
    for label in est.tasks_:
        assert est.buffer_.offered[label] == int((gait[2] == label).sum())
        windows, _ = est.rehearsal_samples_[label]
        assert len(windows) == min(est.rehearsal_size // 3, int((gait[2] == label).sum()))


# ------------------------------------------------------- dynamics models that see a history


@pytest.fixture(scope="module")
def sines():
    t = np.arange(600) / 100
    X = np.c_[np.sin(2 * np.pi * t), np.cos(2 * np.pi * t), np.sin(4 * np.pi * t)]
    y = np.sin(2 * np.pi * t + 0.5)
    task = np.repeat(["a", "b"], 300)
    return X, y, task


def _fit_sines(data, **params):
    X, y, task = data
    est = prospective(**params)
    for label in ("a", "b"):
        est.partial_fit(X[task == label], y[task == label], task=label)
    return est


def test_history_one_is_the_paper_model(sines):
    default = _fit_sines(sines)
    explicit = _fit_sines(sines, dynamics_history=1)
    np.testing.assert_array_equal(default.predict(sines[0], task="a"),
                                  explicit.predict(sines[0], task="a"))
    assert default.strategy_.dynamics_[0].net[0].in_features == 3 + 1


def test_history_window_changes_the_imagined_samples(sines):
    short, long = _fit_sines(sines), _fit_sines(sines, dynamics_history=4)
    assert long.strategy_.dynamics_[0].net[0].in_features == 4 * 3 + 1
    a_short = short.rehearsal_samples_["a"][0]
    a_long = long.rehearsal_samples_["a"][0]
    half = len(a_long) // 2
    # Same kept steps and originals; the imagined newest sample differs.
    torch.testing.assert_close(a_long[:half], a_short[:half])
    assert not torch.allclose(a_long[half:, -1], a_short[half:, -1])
    assert "a" in long.strategy_.dynamics_sensitivity_


def test_history_longer_than_the_window_is_refused(sines):
    X, y, task = sines
    with pytest.raises(ValueError, match="longer than the window"):
        prospective(dynamics_history=WINDOW + 1).partial_fit(X[:300], y[:300])


def test_history_model_survives_save_and_load(sines, tmp_path):
    est = _fit_sines(sines, dynamics_history=3, horizon=2)
    save_model(est, tmp_path / "m.pt")
    loaded = load_model(tmp_path / "m.pt")
    X = sines[0]
    np.testing.assert_array_equal(loaded.predict(X, task="b"), est.predict(X, task="b"))
    for i, g in est.strategy_.dynamics_.items():
        for p, q in zip(g.parameters(), loaded.strategy_.dynamics_[i].parameters()):
            torch.testing.assert_close(p, q)
    loaded.partial_fit(X[:300], sines[1][:300], task="c")
    assert loaded.tasks_[-1] == "c"


def test_an_ensemble_stops_imagined_rollouts_where_it_disagrees():
    X, y, sequence, task = coded_recording()
    common = dict(horizon=6, n_dynamics=3, dynamics_epochs=2)
    never = fit(X, y, sequence, task, **common)
    always = fit(X, y, sequence, task, max_disagreement=1e-9, **common)
    assert isinstance(never.strategy_.dynamics_[0], DynamicsEnsemble)
    items = never.buffer_.items["a"]
    _, _, _, steps = never.strategy_.imagine(never.module_, 0, items)
    assert steps.max() > 1  # without a threshold the rollouts run their course
    _, targets, originals, steps = always.strategy_.imagine(always.module_, 0,
                                                            always.buffer_.items["a"])
    # Members always disagree by more than 1e-9: every rollout stops before its first step,
    # so what is rehearsed is the recorded window ending at k - 1 and its target.
    assert steps.max() == 0
    np.testing.assert_array_equal(originals, always.buffer_.items["a"].windows[:, :-1])
    np.testing.assert_allclose(targets, always.buffer_.items["a"].paths[:, 0])


def test_rollout_loss_trains_on_multi_step_sequences_inside_each_trial():
    X, y, sequence, task = coded_recording()
    est = fit(X, y, sequence, task, dynamics_rollout=5, dynamics_epochs=2)
    assert isinstance(est.strategy_.dynamics_[0], DynamicsModel)
    xs, ys, segment = torch.arange(12.0)[:, None], torch.zeros(12, 1), np.repeat([0, 1], 6)
    inputs, target = rollout_sequences((xs, ys, segment), 3)
    # Starts 0-2 and 6-8: every sequence stays in its trial.
    assert inputs["x"][:, 0].tolist() == [0.0, 1.0, 2.0, 6.0, 7.0, 8.0]
    assert target[:, :, 0].tolist()[0] == [1.0, 2.0, 3.0]
    assert inputs["y"].shape == (6, 3, 1)
    with pytest.raises(ValueError, match="dynamics_history=1"):
        fit(X, y, sequence, task, dynamics_rollout=3, dynamics_history=2, dynamics_epochs=1)


def test_a_fittable_coupling_is_fitted_per_task_on_the_recording():
    X, y, sequence, task = coded_recording()
    device = np.r_[y[0], y[:-1]]  # an encoder: the last commanded angle
    X = np.c_[X, device]
    coupling = StructuredCoupling([3], command_lags=1)
    est = fit(X, y, sequence, task, coupling=coupling, horizon=3)
    assert not hasattr(coupling, "gain_")  # the configured object stays unfitted
    fitted = est.strategy_.couplings_
    assert sorted(fitted) == [0, 1]
    for c in fitted.values():
        assert c.gain_[0, 0, 0] == pytest.approx(1.0, abs=0.01)
    assert not est.strategy_.dynamics_sensitivity_["a"].ignores_angle


def device_plant(n_trials=4, length=400, gain=0.8, seed=0):
    """A plant with a known command pathway: two body channels (AR(1)) and a device
    channel ``dev[k+1] = 0.3 dev[k] + 0.5 body0[k] + gain * y[k]``, with the angle ``y``
    a process of its own (not predictable from the state, so a learned g can identify
    its effect)."""
    rng = np.random.default_rng(seed)
    parts_x, parts_y = [], []
    for _ in range(n_trials):
        body, y, dev = np.zeros((length, 2)), np.zeros(length), np.zeros(length)
        for k in range(1, length):
            body[k] = 0.95 * body[k - 1] + rng.normal(scale=0.3, size=2)
            y[k] = 0.5 * y[k - 1] + rng.normal()
            dev[k] = 0.3 * dev[k - 1] + 0.5 * body[k - 1, 0] + gain * y[k - 1]
        parts_x.append(np.c_[body, dev])
        parts_y.append(y)
    sequence = np.repeat(np.arange(n_trials), length)
    return np.concatenate(parts_x), np.concatenate(parts_y), sequence


def true_step(x, y, gain=0.8):
    """The plant's one-step map (the body's part is not a function of ``(x, y)``; only
    its response to the angle, none, matters for the sensitivity)."""
    return np.c_[x[:, :2], 0.3 * x[:, 2:] + 0.5 * x[:, :1] + gain * y]


@pytest.mark.parametrize("variant", [{}, {"dynamics_rollout": 3}, {"n_dynamics": 3}],
                         ids=["g", "g-rollout", "g-ensemble"])
def test_every_learned_g_recovers_the_known_command_pathway(variant):
    """∂x̂_device/∂y of each learned g against the plant's own, in the diagnostic's units
    (feature sds per angle sd): within 25 %, on the device channel."""
    from skprospective.simulation import angle_sensitivity

    X, y, sequence = device_plant()
    est = prospective(backbone_params=SMALL_TCN, horizon=3, max_epochs=1, dynamics_epochs=30,
                      **variant)
    est.partial_fit(X, y, task="a", sequence=sequence)
    learned = est.strategy_.dynamics_sensitivity_["a"]
    inside = sequence[1:] == sequence[:-1]
    truth = angle_sensitivity(true_step, X[:-1][inside], y[:-1][inside, None],
                              X[1:][inside])
    assert learned.most_responsive == truth.most_responsive == 2
    assert not learned.ignores_angle
    assert learned.gain == pytest.approx(truth.gain, rel=0.25)


def driven_recording(n=600, seed=0):
    """Feature 0 is the last sample's angle plus a little noise: g can learn it, and
    "the next sample equals this one" cannot."""
    rng = np.random.default_rng(seed)
    y = rng.normal(size=n)
    X = np.c_[np.r_[0.0, y[:-1]] + 0.05 * rng.normal(size=n), rng.normal(size=n)]
    return X, y, np.repeat(np.arange(6), n // 6), np.repeat(["a", "b"], n // 2)


def test_a_learned_g_without_skill_rehearses_replays_originals(sines):
    # Smooth 100 Hz signals: persistence is nearly exact, a g of two epochs is not.
    est = _fit_sines(sines, imagine_if="skilled")
    strategy = est.strategy_
    assert sorted(strategy.dynamics_skill_) == ["a", "b"]
    assert all(skill < 0 for skill in strategy.dynamics_skill_.values())
    assert not any(strategy.responds_.values())
    for label in ("a", "b"):
        expected, _ = _originals(est.buffer_.items[label], est.buffer_.quota(label))
        torch.testing.assert_close(est.rehearsal_samples_[label][0], expected, rtol=0, atol=0)


def test_a_learned_g_with_skill_imagines():
    X, y, sequence, task = driven_recording()
    est = fit(X, y, sequence, task, imagine_if="skilled", budget="extra", dynamics_epochs=60)
    strategy = est.strategy_
    assert all(skill > 0.25 for skill in strategy.dynamics_skill_.values())
    assert all(strategy.responds_.values())
    for label in ("a", "b"):
        assert len(est.rehearsal_samples_[label][0]) > len(est.buffer_.items[label])


def test_skill_is_measured_on_held_out_transitions_and_saved(tmp_path):
    X, y, sequence, task = driven_recording()
    est = fit(X, y, sequence, task, dynamics_epochs=60)  # measured whatever imagine_if says
    data = est._prepare(split_tasks(X[task == "a"], y[task == "a"], task[task == "a"],
                                    sequence[task == "a"], est.validation_fraction,
                                    est.window)[0]).data
    x_k, _, x_next = data.valid_transitions
    n_train = len(data.windows)
    # Every held-out transition lies after the training part and inside one trial.
    assert len(x_k) > 0 and len(x_k) < len(X[task == "a"]) - n_train
    scaled = (X[task == "a"] - est.x_mean_) / est.x_scale_
    first = np.flatnonzero(np.all(np.isclose(scaled, x_k[0].numpy(), atol=1e-5), axis=1))
    assert first.min() >= n_train
    save_model(est, tmp_path / "model.pt")
    loaded = load_model(tmp_path / "model.pt")
    assert loaded.strategy_.dynamics_skill_ == pytest.approx(est.strategy_.dynamics_skill_)


def test_a_coupling_that_returns_the_recording_has_full_skill():
    X, y, sequence, task = coded_recording()
    est = fit(X, y, sequence, task, coupling=Recorded(), imagine_if="skilled")
    assert est.strategy_.dynamics_skill_ == {"a": pytest.approx(1.0), "b": pytest.approx(1.0)}
