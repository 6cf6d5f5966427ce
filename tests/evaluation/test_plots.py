"""plot_task_matrix and plot_stage_curves."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from skprospective.evaluation import (  # noqa: E402
    ContinualResult,
    plot_stage_curves,
    plot_task_matrix,
)

M = np.array([[0.9, 0.1, -0.2], [0.8, 0.95, 0.3], [0.7, 0.9, 0.97]])


@pytest.fixture
def result():
    return ContinualResult(["a", "b", "c"], {"r2": M, "rmse": 1 - M}, [1.0, 1.0, 1.0], None)


def test_task_matrix_heatmap(result):
    fig, ax = plt.subplots()
    assert plot_task_matrix(result, ax=ax) is ax
    seen, unseen = ax.get_images()
    np.testing.assert_array_equal(np.ma.filled(seen.get_array(), np.nan),
                                  np.where(np.tril(np.ones((3, 3))) > 0, M, np.nan))
    assert unseen.get_alpha() < 1
    texts = [t.get_text() for t in ax.texts]
    assert texts == [f"{v:.2f}" for v in M.ravel()]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["a", "b", "c"]
    assert len(fig.axes) == 2  # with a colour bar
    plt.close(fig)


def test_task_matrix_other_metric_and_no_annotation(result):
    ax = plot_task_matrix(result, metric="rmse", annotate=False)
    assert len(ax.texts) == 0 and ax.get_images()[0].get_cmap().name == "viridis_r"
    plt.close(ax.figure)
    with pytest.raises(ValueError, match="metric"):
        plot_task_matrix(result, metric="mae")


def test_stage_curves_one_line_per_task_from_its_stage(result):
    fig, ax = plt.subplots()
    assert plot_stage_curves(result, ax=ax) is ax
    lines = ax.get_lines()
    assert [line.get_label() for line in lines] == ["a", "b", "c"]
    for j, line in enumerate(lines):
        np.testing.assert_array_equal(line.get_xdata(), np.arange(j, 3))
        np.testing.assert_array_equal(line.get_ydata(), M[j:, j])
    assert ax.get_ylabel() == "R²"
    plt.close(fig)
    with pytest.raises(ValueError, match="metric"):
        plot_stage_curves(result, metric="mae")
