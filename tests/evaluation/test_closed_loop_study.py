"""closed_loop_study on any set of evaluation plants."""

import numpy as np
import pytest

from skprospective.evaluation import closed_loop_models, closed_loop_study


def test_every_plant_scores_the_same_trained_models():
    plants = {"nominal": None, "gain 1.1": {"gain": 1.1}, "lag": {"lag": 0.03}}
    frame = closed_loop_study(seeds=[0], sensing=("onboard",),
                              models={"replay": ("replay", {})}, max_epochs=1,
                              n_segments=2, plants=plants, progress=False)
    assert set(frame["plant"]) == set(plants)
    assert frame.attrs["setup"]["plants"] == plants
    by_plant = {p: part.sort_values("task") for p, part in frame.groupby("plant")}
    # One training per model and seed: open-loop scores do not depend on the plant...
    for part in by_plant.values():
        np.testing.assert_array_equal(part["open_r2"], by_plant["nominal"]["open_r2"])
        np.testing.assert_array_equal(part["train_seconds"],
                                      by_plant["nominal"]["train_seconds"])
    # ...closed-loop ones do: more joint motion than commanded feeds the errors back harder.
    assert not np.allclose(by_plant["gain 1.1"]["closed_rmse"],
                           by_plant["nominal"]["closed_rmse"])
    assert by_plant["gain 1.1"]["closed_rmse"].mean() > by_plant["lag"]["closed_rmse"].mean()


def test_the_learned_g_variants_train_what_their_names_say():
    models = closed_loop_models(horizons=(3,), couplings=("g-rollout", "g-ensemble"))
    assert models["prospective g-rollout H3"][1]["dynamics_rollout"] == 3
    assert models["matched noise g-ensemble H3"][1]["n_dynamics"] > 1
    models = {name: (strategy, {**params, "dynamics_epochs": 2} if params else params)
              for name, (strategy, params) in models.items() if name != "none"}
    frame = closed_loop_study(seeds=[0], sensing=("onboard",), models=models, max_epochs=1,
                              n_segments=2, plants={"nominal": None}, progress=False)
    assert list(dict.fromkeys(frame["model"])) == list(models)
    # Replay has no imagination; every prospective variant reports how it responds to
    # the command and whether it imagined.
    replay = frame[frame["model"] == "replay"]
    assert replay["angle_gain"].isna().all() and replay["imagines"].isna().all()
    learned = frame[frame["model"].str.startswith("prospective")]
    assert learned["angle_gain"].notna().all() and (learned["angle_gain"] >= 0).all()
    assert set(learned["imagines"]) <= {0.0, 1.0}


def test_an_unknown_coupling_is_refused():
    with pytest.raises(ValueError, match="Unknown coupling"):
        closed_loop_models(couplings=("kinematic", "physics"))
