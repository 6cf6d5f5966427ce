"""The folded summary recogniser (what device artifacts run) equals the fitted one."""

import numpy as np
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from skprospective.nn import FoldedSummaryClassifier, SummaryClassifier


@settings(max_examples=40, deadline=None)
@given(n_features=st.integers(1, 6), window=st.integers(1, 40), n_tasks=st.integers(2, 6),
       seed=st.integers(0, 2**16), data=st.data())
def test_folded_summary_equals_the_fitted_recogniser(n_features, window, n_tasks, seed,
                                                     data):
    generator = torch.Generator().manual_seed(seed)
    module = SummaryClassifier(n_features, n_tasks)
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


def test_folded_summary_keeps_every_column_by_default():
    module = SummaryClassifier(2, 3)
    module.fit_scaling(torch.randn(20, 8, 2))
    windows = torch.randn(4, 8, 2)
    torch.testing.assert_close(FoldedSummaryClassifier(module)(windows), module(windows),
                               rtol=1e-4, atol=1e-4)
