"""Parameter counting and budget matching across backbones."""

import pandas as pd
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torch import nn

from skprospective.nn import (
    backbone_parameter_table,
    count_parameters,
    make_backbone,
    size_backbone,
)
from skprospective.nn._sizing import WIDTH_PARAMETERS

MATCHED = ["tcn", "lstm", "transformer", "mlp"]
SHAPES = [(12, 32), (4, 16), (6, 64), (1, 8), (24, 50)]


def tcn_count(n_features, channels=32, n_blocks=3, kernel_size=3):
    """Parameters of TCNBackbone by hand: two causal convs per block, 1x1 skip on the first."""
    conv = channels * channels * kernel_size + channels
    first = (n_features * channels * kernel_size + channels) + conv
    skip = n_features * channels + channels if n_features != channels else 0
    return first + skip + (n_blocks - 1) * 2 * conv


def lstm_count(n_features, hidden):
    """One nn.LSTM layer: four gates, input and recurrent weights, two bias vectors."""
    return 4 * hidden * (n_features + hidden) + 8 * hidden


def test_count_parameters_counts_scalars_and_skips_frozen_when_asked():
    net = nn.Sequential(nn.Linear(3, 2), nn.Linear(2, 1))
    assert count_parameters(net) == 8 + 3
    net[0].weight.requires_grad_(False)
    assert count_parameters(net) == 11
    assert count_parameters(net, trainable_only=True) == 11 - 6
    net.register_buffer("not_a_parameter", net[0].weight.detach().clone())
    assert count_parameters(net) == 11


@pytest.mark.parametrize("n_features, window", SHAPES)
def test_default_target_is_the_default_tcn(n_features, window):
    result = size_backbone("tcn", n_features, window)
    assert result["target_parameters"] == tcn_count(n_features)
    assert result["kwargs"] == {"channels": 32}
    assert result["ratio"] == 1.0


@pytest.mark.parametrize("name", MATCHED)
@pytest.mark.parametrize("n_features, window", SHAPES)
def test_matched_backbones_within_15_percent(name, n_features, window):
    result = size_backbone(name, n_features, window)
    assert 0.85 <= result["ratio"] <= 1.15, result
    # The reported count is the count of the module the kwargs build.
    net = make_backbone(name, n_features, window, **result["kwargs"])
    assert count_parameters(net) == result["n_parameters"]
    assert result["n_parameters"] == pytest.approx(result["ratio"] * result["target_parameters"])


@pytest.mark.parametrize("name", MATCHED + ["linear"])
@pytest.mark.parametrize("n_features, window", [(12, 32), (4, 16)])
def test_chosen_width_beats_its_neighbours(name, n_features, window):
    result = size_backbone(name, n_features, window)
    width_name = WIDTH_PARAMETERS[name]
    width = result["kwargs"][width_name]
    step = 4 if name == "transformer" else 1  # default nhead
    error = abs(result["n_parameters"] - result["target_parameters"])
    for other in (width - step, width + step):
        if other < 1:
            continue
        count = count_parameters(make_backbone(name, n_features, window, **{width_name: other}))
        assert abs(count - result["target_parameters"]) >= error


def test_linear_gets_close_when_the_budget_allows():
    # (12 * 32 + 1) * 44 = 16940 against the TCN's 17120.
    result = size_backbone("linear", 12, 32)
    assert result["kwargs"] == {"out_features": 44}
    assert result["n_parameters"] == 16940
    assert 0.85 <= result["ratio"] <= 1.15


def test_linear_cannot_go_below_one_output():
    # A 3-channel, 2000-row window needs 6001 parameters for a single output.
    result = size_backbone("linear", 3, 2000, target_parameters=1000)
    assert result["kwargs"] == {"out_features": 1}
    assert result["n_parameters"] == 6001
    assert result["ratio"] > 1.15


@settings(max_examples=40, deadline=None)
@given(n_features=st.integers(1, 30), target=st.integers(200, 200_000))
def test_lstm_width_is_the_exact_optimum(n_features, target):
    result = size_backbone("lstm", n_features, 16, target_parameters=target)
    best = min(range(1, 400), key=lambda h: (abs(lstm_count(n_features, h) - target), h))
    assert result["kwargs"] == {"hidden_size": best}
    assert result["n_parameters"] == lstm_count(n_features, best)


def test_explicit_target_and_reference_kwargs():
    assert size_backbone("mlp", 12, 32, target_parameters=5000)["target_parameters"] == 5000
    wide = size_backbone("lstm", 12, 32, channels=64)
    assert wide["target_parameters"] == tcn_count(12, channels=64)
    assert 0.85 <= wide["ratio"] <= 1.15
    by_lstm = size_backbone("tcn", 12, 32, reference="lstm", hidden_size=100)
    assert by_lstm["target_parameters"] == lstm_count(12, 100)


def test_fixed_backbone_kwargs_are_kept_and_width_is_refused():
    result = size_backbone("transformer", 12, 32, backbone_kwargs={"nhead": 2, "num_layers": 1})
    assert result["kwargs"]["nhead"] == 2 and result["kwargs"]["num_layers"] == 1
    assert result["kwargs"]["d_model"] % 2 == 0
    assert 0.85 <= result["ratio"] <= 1.15
    with pytest.raises(ValueError, match="'hidden_size'"):
        size_backbone("lstm", 12, 32, backbone_kwargs={"hidden_size": 10})


def test_bad_names_and_targets():
    with pytest.raises(ValueError, match="unknown backbone"):
        size_backbone("gru", 12, 32)
    with pytest.raises(ValueError, match="positive"):
        size_backbone("mlp", 12, 32, target_parameters=0)


def test_parameter_table():
    table = backbone_parameter_table(
        12, 32, backbone_kwargs={"transformer": {"positional": "sinusoidal"}}
    )
    assert isinstance(table, pd.DataFrame)
    assert list(table.columns) == [
        "backbone",
        "kwargs",
        "n_parameters",
        "target_parameters",
        "ratio",
    ]
    assert list(table["backbone"]) == ["tcn", "lstm", "transformer", "mlp", "linear"]
    assert (table["target_parameters"] == tcn_count(12)).all()
    assert table.set_index("backbone").loc["transformer", "kwargs"]["positional"] == "sinusoidal"
    assert table["ratio"].between(0.85, 1.15).all()
    subset = backbone_parameter_table(4, 16, backbones=["mlp"], target_parameters=3000)
    assert list(subset["backbone"]) == ["mlp"]
    assert subset["target_parameters"].item() == 3000


def test_sizing_leaves_the_global_seed_alone():
    torch.manual_seed(7)
    expected = torch.rand(3)
    torch.manual_seed(7)
    backbone_parameter_table(12, 32)
    assert torch.equal(torch.rand(3), expected)
