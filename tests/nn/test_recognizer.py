"""The folded summary recogniser (what device artifacts run) equals the fitted one."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from skprospective.nn import FoldedSummaryClassifier, SummaryClassifier
from skprospective.nn._recognizer import summary_statistics


@settings(max_examples=40, deadline=None)
@given(n_features=st.integers(1, 6), window=st.integers(1, 40), n_tasks=st.integers(2, 6),
       seed=st.integers(0, 2**16), data=st.data())
def test_folded_summary_equals_the_fitted_recogniser(n_features, window, n_tasks, seed,
                                                     data):
    generator = torch.Generator().manual_seed(seed)
    # With a limit, the windows below (twice the training scale) cross it often.
    clip = data.draw(st.one_of(st.none(), st.floats(0.5, 4.0)))
    module = SummaryClassifier(n_features, n_tasks, clip=clip)
    with torch.no_grad():
        module.out.weight.normal_(generator=generator)
        module.out.bias.normal_(generator=generator)
    # Channels on different scales, one of them constant (sd of the statistic 0).
    train = torch.randn(64, window, n_features, generator=generator) * torch.logspace(
        -2, 2, n_features)
    train[..., 0] = 3.0
    module.fit_scaling(train)
    columns = data.draw(st.lists(st.integers(0, n_tasks - 1), min_size=1, max_size=n_tasks,
                                 unique=True))
    folded = FoldedSummaryClassifier(module, columns)
    windows = torch.randn(9, window, n_features, generator=generator) * 2
    with torch.no_grad():
        expected = module(windows)[:, columns]
        got = folded(windows)
    assert got.shape == (9, len(columns))
    np.testing.assert_allclose(got.numpy(), expected.numpy(),
                               rtol=1e-4, atol=1e-3 * float(expected.abs().max()) + 1e-4)
    # Folding copies what it needs: refitting the recogniser does not change it.
    before = folded(windows).detach().clone()
    module.fit_scaling(train * 5)
    torch.testing.assert_close(folded(windows).detach(), before)


@pytest.mark.parametrize("length", [None, 4])
def test_a_limit_bounds_what_a_glitch_in_one_channel_can_do(length):
    generator = torch.Generator().manual_seed(0)
    limited = SummaryClassifier(3, 4, length=length, clip=3.0)
    limited.fit_scaling(torch.randn(200, 16, 3, generator=generator))
    with torch.no_grad():
        limited.out.weight.normal_(generator=generator)
    unlimited = SummaryClassifier(3, 4, length=length)
    unlimited.load_state_dict(limited.state_dict())
    folded = FoldedSummaryClassifier(limited)
    quiet = torch.randn(200, 16, 3, generator=generator)
    with torch.no_grad():
        # Windows whose statistics stay inside the limit: the limit changes nothing.
        z = (summary_statistics(quiet, length) - limited.stat_mean) / limited.stat_scale
        quiet = quiet[(z.abs() < 3.0).all(dim=1)][:50]
        assert len(quiet) == 50
        torch.testing.assert_close(limited(quiet), unlimited(quiet))
        logits = {}
        for size in (1e3, 1e6):
            glitch = quiet.clone()
            glitch[:, 10, 1] += size  # one sample of one channel
            logits[size] = (limited(glitch), folded(glitch), unlimited(glitch))
    # Limited: a spike a thousand times larger moves the logits no further (saturated),
    # in the artifact's folded form too; unlimited, they grow with the spike.
    torch.testing.assert_close(logits[1e3][0], logits[1e6][0])
    torch.testing.assert_close(logits[1e6][1], logits[1e6][0], rtol=1e-4, atol=1e-3)
    assert (logits[1e6][2] - logits[1e3][2]).abs().max() > 100 * (
        logits[1e3][0] - unlimited(quiet)).abs().max()


def test_a_limit_must_be_positive():
    for bad in (0, -1.0):
        with pytest.raises(ValueError, match="clip"):
            SummaryClassifier(1, 2, clip=bad)


def test_folded_summary_keeps_every_column_by_default():
    module = SummaryClassifier(2, 3)
    module.fit_scaling(torch.randn(20, 8, 2))
    windows = torch.randn(4, 8, 2)
    torch.testing.assert_close(FoldedSummaryClassifier(module)(windows), module(windows),
                               rtol=1e-4, atol=1e-4)


@settings(max_examples=40, deadline=None)
@given(n_features=st.integers(1, 4), window=st.integers(1, 24), seed=st.integers(0, 2**16),
       data=st.data())
def test_sliding_statistics_average_every_sub_window(n_features, window, seed, data):
    from skprospective.nn._recognizer import sliding_statistics, window_statistics

    length = data.draw(st.integers(1, window))
    windows = torch.randn(5, window, n_features,
                          generator=torch.Generator().manual_seed(seed)) * 3
    by_hand = torch.stack([window_statistics(windows[:, end - length:end])
                           for end in range(length, window + 1)]).mean(dim=0)
    torch.testing.assert_close(sliding_statistics(windows, length), by_hand,
                               rtol=1e-4, atol=1e-4)


def fitted_twins(n_features, n_tasks, window, seed, twin, **params):
    """A ``SummaryClassifier(**params)`` with random weights, scaled on random windows, the
    same weights in ``SummaryClassifier(**twin)``, and the generator to draw more from."""
    generator = torch.Generator().manual_seed(seed)
    module = SummaryClassifier(n_features, n_tasks, **params)
    with torch.no_grad():
        module.out.weight.normal_(generator=generator)
    module.fit_scaling(torch.randn(40, window, n_features, generator=generator))
    other = SummaryClassifier(n_features, n_tasks, **twin)
    other.load_state_dict(module.state_dict())
    return module, other, generator


@settings(max_examples=30, deadline=None)
@given(n_features=st.integers(1, 4), window=st.integers(2, 24), n_tasks=st.integers(2, 5),
       seed=st.integers(0, 2**16), data=st.data())
def test_a_sub_window_recogniser_averages_its_sub_windows_logits(n_features, window,
                                                                 n_tasks, seed, data):
    length = data.draw(st.integers(1, window - 1))
    # The twin: the same model, one sub-window at a time.
    module, whole, generator = fitted_twins(n_features, n_tasks, window, seed, {},
                                            length=length)
    windows = torch.randn(6, window, n_features, generator=generator)
    with torch.no_grad():
        expected = torch.stack([whole(windows[:, end - length:end])
                                for end in range(length, window + 1)]).mean(dim=0)
        got = module(windows)
        folded = FoldedSummaryClassifier(module)(windows)
    torch.testing.assert_close(got, expected, rtol=1e-3, atol=1e-3)
    torch.testing.assert_close(folded, got, rtol=1e-3, atol=1e-3)


def test_fit_scaling_of_a_sub_window_recogniser_reads_the_newest_samples():
    module = SummaryClassifier(1, 2, length=2)
    windows = torch.tensor([[[5.0], [1.0], [3.0]], [[-7.0], [0.0], [2.0]]])
    module.fit_scaling(windows)
    # Means of the newest two samples: 2 and 1.
    assert module.stat_mean[0].item() == pytest.approx(1.5)
    with pytest.raises(ValueError, match="length must be a positive"):
        SummaryClassifier(1, 2, length=0)


@settings(max_examples=30, deadline=None)
@given(n_features=st.integers(1, 4), window=st.integers(2, 24), n_tasks=st.integers(2, 5),
       seed=st.integers(0, 2**16), data=st.data())
def test_a_span_recogniser_is_the_same_model_on_the_newest_samples(n_features, window,
                                                                   n_tasks, seed, data):
    span = data.draw(st.integers(1, window - 1))
    length = data.draw(st.one_of(st.none(), st.integers(1, span)))
    module, unspanned, generator = fitted_twins(n_features, n_tasks, window, seed,
                                                {"length": length}, length=length, span=span)
    windows = torch.randn(6, window, n_features, generator=generator)
    with torch.no_grad():
        expected = unspanned(windows[:, -span:])
        got = module(windows)
        folded = FoldedSummaryClassifier(module)(windows)
        # What lies before the span cannot change the logits.
        shuffled = windows.clone()
        shuffled[:, :window - span] = torch.randn(6, window - span, n_features,
                                                  generator=generator) * 10
        moved = module(shuffled)
    torch.testing.assert_close(got, expected)
    torch.testing.assert_close(moved, got)
    torch.testing.assert_close(folded, got, rtol=1e-3, atol=1e-3)


def test_fit_scaling_of_a_span_recogniser_reads_its_newest_samples():
    windows = torch.tensor([[[5.0], [1.0], [3.0]], [[-7.0], [0.0], [2.0]]])
    span = SummaryClassifier(1, 2, span=2)
    span.fit_scaling(windows)
    assert span.stat_mean[0].item() == pytest.approx(1.5)  # means of the newest two: 2, 1
    both = SummaryClassifier(1, 2, length=1, span=2)  # sub-windows of 1 inside the span
    both.fit_scaling(windows)
    assert both.stat_mean[0].item() == pytest.approx(2.5)  # the newest samples: 3, 2
    with pytest.raises(ValueError, match="span must be a positive"):
        SummaryClassifier(1, 2, span=0)
