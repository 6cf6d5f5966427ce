"""closed_loop_study on any set of evaluation plants."""

import numpy as np

from skprospective.evaluation import closed_loop_study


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
