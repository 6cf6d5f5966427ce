"""Task-free inference: the mode recogniser and routing by it."""

import numpy as np
import pytest

from skprospective.datasets import make_gait_tasks
from tests.helpers import incremental, learn, make_gait, task_parts


@pytest.fixture(scope="module")
def three_tasks():
    """Three clearly different synthetic gait tasks (synthetic)."""
    bunch = make_gait_tasks(n_tasks=3, n_samples=400, shift=2.0, random_state=1)
    return (bunch.data.to_numpy(), np.asarray(bunch.target, dtype=float).ravel(),
            np.asarray(bunch.task), np.asarray(bunch.sequence))


@pytest.fixture(scope="module", params=["summary", "summary/logistic", "features",
                                        "windows"])
def fitted(request, three_tasks):
    kind, _, classifier = request.param.partition("/")
    est = incremental(strategy="replay", recognizer=kind, max_epochs=4,
                      recognizer_epochs=30, recognizer_classifier=classifier or "lda")
    return learn(est, three_tasks), three_tasks


def test_recogniser_learns_every_task_with_rehearsal(fitted):
    est, (X, y, task, sequence) = fitted
    proba = est.predict_task_proba(X, sequence=sequence)
    assert proba.shape == (len(X), 3)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0, atol=1e-5)
    predicted = est.predict_task(X, sequence=sequence)
    accuracy = {t: np.mean(predicted[task == t] == t) for t in est.tasks_}
    # Every task well above chance (1/3), the first one too, which only rehearsal keeps.
    assert min(accuracy.values()) > 0.7, accuracy


def test_auto_routing_with_a_correct_recogniser_equals_oracle_routing(fitted):
    est, (X, y, task, sequence) = fitted
    recognised = est.predict_task(X, sequence=sequence)
    oracle_of_recognised = est.predict(X, task=recognised, sequence=sequence)
    np.testing.assert_array_equal(est.predict(X, task="auto", sequence=sequence),
                                  oracle_of_recognised)
    right = recognised == task
    np.testing.assert_array_equal(
        est.predict(X, task="auto", sequence=sequence)[right],
        est.predict(X, task=task, sequence=sequence)[right])


def test_soft_routing_blends_the_heads_by_the_probabilities(fitted):
    est, (X, y, task, sequence) = fitted
    proba = est.predict_task_proba(X, sequence=sequence)
    heads = np.stack([est.predict(X, task=t, sequence=sequence) for t in est.tasks_], axis=1)
    np.testing.assert_allclose(est.predict(X, task="soft", sequence=sequence),
                               (heads * proba).sum(axis=1), rtol=1e-5, atol=1e-4)


def test_without_rehearsal_the_recogniser_forgets_earlier_modes(three_tasks):
    X, y, task, sequence = three_tasks
    common = dict(max_epochs=4, recognizer_epochs=30)
    accuracy = {}
    for strategy in ("replay", "none"):
        est = learn(incremental(strategy=strategy, **common), three_tasks)
        first = task == est.tasks_[0]
        accuracy[strategy] = np.mean(est.predict_task(X[first], sequence=sequence[first])
                                     == est.tasks_[0])
    assert accuracy["replay"] > accuracy["none"] + 0.5, accuracy


@pytest.mark.parametrize("kind", ["summary", "features"])
def test_regression_is_unchanged_by_the_recogniser(three_tasks, kind):
    X, y, task, sequence = three_tasks
    a = learn(incremental(recognizer=kind), three_tasks)
    b = learn(incremental(recognizer=None), three_tasks)
    for t in a.tasks_:
        np.testing.assert_array_equal(a.predict(X, task=t), b.predict(X, task=t))
    assert b.recognizer_ is None and a.recognizer_.kind == kind


def test_summary_recogniser_reads_the_window_statistics():
    """The summary classifier is a linear model of per-channel statistics: a mode that
    differs only in one channel's spread is told apart, standardised by its own buffers."""
    import torch

    from skprospective.nn import SummaryClassifier
    from skprospective.nn._recognizer import window_statistics

    rng = torch.Generator().manual_seed(0)
    calm = torch.randn(200, 16, 3, generator=rng) * torch.tensor([1.0, 1.0, 0.2])
    busy = torch.randn(200, 16, 3, generator=rng) * torch.tensor([1.0, 1.0, 3.0])
    windows = torch.cat([calm, busy])
    module = SummaryClassifier(3, 2)
    standardised = module.fit_scaling(windows)
    stats = window_statistics(windows)
    torch.testing.assert_close(standardised.mean(0), torch.zeros(15), atol=1e-5, rtol=0)
    torch.testing.assert_close(module.stat_mean, stats.mean(0))
    # The sd of channel 2 (statistic 3 + 2) alone separates the modes.
    assert (stats[:200, 5].max() < stats[200:, 5].min()).item()
    np.testing.assert_allclose(window_statistics(torch.ones(1, 4, 2)).numpy(),
                               [[1, 1, 1e-3, 1e-3, 1, 1, 1, 1, 1, 1]], atol=1e-6)


def test_no_recogniser_is_a_clear_error():
    X, y, task, sequence = make_gait()
    parts = task_parts((X, y, task, sequence))
    one = incremental().partial_fit(*parts[task[0]][:2])
    with pytest.raises(ValueError, match="one task"):
        one.predict(X[:5], task="auto")
    shared = learn(incremental(head="shared"), (X, y, task, sequence))
    with pytest.raises(ValueError, match="shared"):
        shared.predict_task(X[:5])
    off = learn(incremental(recognizer=None), (X, y, task, sequence))
    with pytest.raises(ValueError, match="recognizer=None"):
        off.predict(X[:5], task="soft")
    fitted = learn(incremental(), (X, y, task, sequence))
    with pytest.raises(ValueError, match="features"):
        fitted.predict_task(X[:5, :2])
    with pytest.raises(ValueError, match="reserved"):
        incremental().fit(X, y, task=np.full(len(X), "auto"))


@pytest.mark.parametrize("n_classes", [2, 4])
def test_summary_solver_equals_scikit_learns_logistic_regression(n_classes):
    """The summary recogniser's layer is the optimum of the L2 logistic regression, in
    the binary form too (one logit, split over two rows of the layer)."""
    import torch
    from sklearn.linear_model import LogisticRegression

    from skprospective.estimators._recognizer import fit_logistic

    rng = np.random.default_rng(0)
    labels = rng.integers(0, n_classes, 300)
    inputs = rng.normal(size=(300, 6)) + labels[:, None] * [1.0, -0.5, 0, 0, 0, 0]
    weight = np.linspace(0.5, 2.0, n_classes)
    layer = torch.nn.Linear(6, n_classes)
    fit_logistic(layer, inputs, labels, weight)
    with torch.no_grad():
        ours = torch.softmax(layer(torch.as_tensor(inputs, dtype=torch.float32)), 1).numpy()
    reference = LogisticRegression(max_iter=5000).fit(inputs, labels,
                                                      sample_weight=weight[labels])
    np.testing.assert_allclose(ours, reference.predict_proba(inputs), atol=1e-5)


@pytest.mark.parametrize("n_classes", [2, 4])
def test_summary_lda_equals_scikit_learns_shrinkage_lda(n_classes):
    """The default summary classifier's layer gives the posterior of scikit-learn's
    shrinkage LDA with equal priors, whatever the class frequencies, in the binary form
    too."""
    import torch
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis

    from skprospective.estimators._recognizer import fit_lda

    rng = np.random.default_rng(0)
    labels = np.minimum(rng.geometric(0.4, 300) - 1, n_classes - 1)  # unbalanced
    inputs = rng.normal(size=(300, 6)) + labels[:, None] * [1.0, -0.5, 0, 0, 0, 0]
    inputs[:, 5] = inputs[:, 4] + 1e-3 * rng.normal(size=300)  # nearly collinear
    layer = torch.nn.Linear(6, n_classes)
    fit_lda(layer, inputs, labels)
    with torch.no_grad():
        ours = torch.softmax(layer(torch.as_tensor(inputs, dtype=torch.float32)), 1).numpy()
    reference = LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto",
                                           priors=np.full(n_classes, 1 / n_classes))
    np.testing.assert_allclose(ours, reference.fit(inputs, labels).predict_proba(inputs),
                               atol=1e-5)
    frequent = LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto").fit(inputs, labels)
    assert not np.allclose(ours, frequent.predict_proba(inputs), atol=1e-3)


def test_summary_lda_takes_a_task_with_one_rehearsal_sample_quietly():
    """A task kept by one rehearsal sample has no spread of its own: LDA pools the others'
    covariance, warns nothing, and still recognises the sample's neighbourhood."""
    import warnings

    import torch

    from skprospective.estimators._recognizer import fit_lda

    rng = np.random.default_rng(2)
    inputs = np.vstack([rng.normal(size=(60, 4)), [[6.0, 6.0, 0.0, 0.0]]])
    labels = np.r_[np.zeros(60, dtype=int), 1]
    layer = torch.nn.Linear(4, 2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fit_lda(layer, inputs, labels)
    with torch.no_grad():
        proba = torch.softmax(layer(torch.tensor([[6.0, 6.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])),
                              1).numpy()
    assert np.isfinite(proba).all()
    assert proba[0, 1] > 0.9 and proba[1, 0] > 0.9


@pytest.mark.parametrize("fitter", ["logistic", "lda"])
def test_summary_solver_gives_absent_classes_no_probability(fitter):
    import torch

    from skprospective.estimators._recognizer import fit_lda, fit_logistic

    rng = np.random.default_rng(1)
    inputs = rng.normal(size=(50, 3))
    for labels in (np.where(inputs[:, 0] > 0, 0, 2), np.full(50, 1)):
        layer = torch.nn.Linear(3, 3)
        if fitter == "lda":
            fit_lda(layer, inputs, labels)
        else:
            fit_logistic(layer, inputs, labels, np.ones(3))
        with torch.no_grad():
            proba = torch.softmax(layer(torch.as_tensor(inputs, dtype=torch.float32)), 1)
        absent = sorted(set(range(3)) - set(labels))
        assert proba[:, absent].max() < 1e-6
        np.testing.assert_allclose(proba.sum(1).numpy(), 1.0, atol=1e-6)
    assert proba[:, 1].min() > 1 - 1e-6  # one class seen: it is certain


@pytest.mark.parametrize(("window", "setting", "expected"), [
    (32, "auto", 16), (8, "auto", 4), (5, "auto", 2), (3, "auto", None),
    (8, None, None), (8, 3, 3), (8, 8, None), (8, 20, None)])
def test_recognizer_window_sets_the_summary_sub_window(window, setting, expected):
    from skprospective.estimators._recognizer import summary_length

    est = incremental(window=window, recognizer_window=setting)
    assert summary_length(est) == expected
    if window <= 8:  # a fitted model's recogniser reads that length
        X, y, task, sequence = make_gait()
        est.fit(X, y, task=task, sequence=sequence)
        assert est.recognizer_.length == expected


def test_recognizer_window_is_validated():
    X, y, task, sequence = make_gait()
    for bad in (0, "half", 2.5):
        with pytest.raises(ValueError, match="recognizer_window"):
            incremental(recognizer_window=bad).fit(X, y, task=task, sequence=sequence)


@pytest.mark.parametrize(("window", "span", "setting", "expected"), [
    (8, None, None, (None, None)), (8, 4, None, (None, 4)), (8, 8, None, (None, None)),
    (8, 12, 3, (3, None)), (8, 4, 2, (2, 4)), (8, 4, 4, (None, 4)), (8, 4, 6, (None, 4)),
    (32, 16, "auto", (8, 16)), (8, 6, "auto", (3, 6)), (8, 3, "auto", (None, 3))])
def test_recognizer_span_sets_what_the_summary_reads(window, span, setting, expected):
    from skprospective.estimators._recognizer import summary_length, summary_span

    est = incremental(window=window, recognizer_window=setting, recognizer_span=span)
    assert (summary_length(est), summary_span(est)) == expected
    if window <= 8:  # a fitted model's recogniser reads that
        X, y, task, sequence = make_gait()
        est.fit(X, y, task=task, sequence=sequence)
        assert (est.recognizer_.length, est.recognizer_.span) == expected


def test_recognizer_classifier_chooses_the_summary_fit_and_is_validated(three_tasks):
    """Both classifiers recognise the three tasks from the same windows, with different
    layers and the same regression; anything else is a clear error."""
    X, y, task, sequence = three_tasks
    models = {c: learn(incremental(strategy="replay", max_epochs=2, recognizer_classifier=c),
                       three_tasks) for c in ("lda", "logistic")}
    lda, logistic = models["lda"], models["logistic"]
    assert not np.allclose(lda.recognizer_.out.weight.detach().numpy(),
                           logistic.recognizer_.out.weight.detach().numpy())
    for est in models.values():
        assert np.mean(est.predict_task(X, sequence=sequence) == task) > 0.9
    np.testing.assert_array_equal(lda.predict(X, task=task, sequence=sequence),
                                  logistic.predict(X, task=task, sequence=sequence))
    with pytest.raises(ValueError, match="recognizer_classifier"):
        incremental(recognizer_classifier="svm").fit(X[:200], y[:200], task=task[:200])


def test_recognizer_span_is_validated():
    X, y, task, sequence = make_gait()
    for bad in (0, "auto", 2.5):
        with pytest.raises(ValueError, match="recognizer_span"):
            incremental(recognizer_span=bad).fit(X, y, task=task, sequence=sequence)


@pytest.fixture(scope="module")
def opencap_three():
    """Three bundled OpenCap activities (real: 81 residual-body channels), learned in
    order with the statistics limited (the default) and unlimited."""
    from skprospective.datasets import load_opencap_activities, residual_limb

    bunch = residual_limb(load_opencap_activities(target="knee_angle_r"),
                          target="knee_angle_r", level="transfemoral")
    X, y = bunch.data.to_numpy(), np.asarray(bunch.target, dtype=float).ravel()
    task, sequence = np.asarray(bunch.task), np.asarray(bunch.sequence)
    models = {}
    for clip in (6.0, None):
        est = incremental(strategy="replay", max_epochs=1, recognizer_clip=clip)
        for label in ("walking", "sit_to_stand", "squat"):
            part = task == label
            est.partial_fit(X[part], y[part], task=label, sequence=sequence[part])
        models[clip] = est
    walking = X[sequence == sequence[task == "walking"][0]][:120]  # one walking trial
    return models, walking


def test_recognizer_clip_keeps_a_glitch_in_one_channel_from_switching_the_mode(
        opencap_three):
    """A one-sample spike in one sensor channel (a glitch) flips the unlimited linear
    recogniser to another mode, for some window that holds it, on many channels; limited
    to the default ±6 training sds, on few."""
    models, walking = opencap_three
    for est in models.values():
        assert np.all(est.predict_task(walking) == "walking")
    glitches = []
    for channel in range(walking.shape[1]):
        for sign in (1, -1):
            glitch = walking.copy()
            glitch[60, channel] += sign * (1e3 * walking[:, channel].std() + 1e3)
            glitches.append(glitch)
    copy = np.repeat(np.arange(len(glitches)), len(walking))  # a trial of its own each
    flipped = {}
    for clip, est in models.items():
        recognised = est.predict_task(np.concatenate(glitches), sequence=copy)
        flipped[clip] = np.mean([np.any(recognised[copy == i] != "walking")
                                 for i in range(len(glitches))])
    # Measured on this data: 77 of 162 glitches unlimited, 2 limited.
    assert flipped[None] > 0.3 and flipped[6.0] < 0.05, flipped


def test_recognizer_clip_survives_save_load_and_export(opencap_three, tmp_path):
    import onnxruntime as ort

    from skprospective import load_model, save_model
    from skprospective.deploy import export_model
    from skprospective.preprocessing import causal_window_indices

    models, walking = opencap_three
    est = models[6.0]
    assert est.recognizer_.clip == 6.0 and models[None].recognizer_.clip is None
    glitch = walking.copy()
    glitch[60] += 1e3  # every channel: every statistic beyond the limit
    save_model(est, tmp_path / "model.skp")
    loaded = load_model(tmp_path / "model.skp")
    assert loaded.recognizer_clip == 6.0 and loaded.recognizer_.clip == 6.0
    np.testing.assert_array_equal(loaded.predict_task_proba(glitch),
                                  est.predict_task_proba(glitch))
    # The ONNX artifact limits the statistics too: its probabilities are the estimator's.
    meta = export_model(est, tmp_path / "model.onnx", sampling_rate=100)
    assert meta["recognizer_settings"]["recognizer_clip"] == 6.0
    session = ort.InferenceSession(str(tmp_path / "model.onnx"),
                                   providers=["CPUExecutionProvider"])
    windows = glitch[causal_window_indices(len(glitch), est.window)].astype(np.float32)
    proba = session.run(["task_proba"], {"windows": windows})[0]
    np.testing.assert_allclose(proba, est.predict_task_proba(glitch), atol=1e-4)
    assert not np.allclose(models[None].predict_task_proba(glitch), proba, atol=1e-2)


def test_recognizer_clip_is_validated():
    X, y, task, sequence = make_gait()
    for bad in (0, -1.0, "auto"):
        with pytest.raises(ValueError, match="recognizer_clip"):
            incremental(recognizer_clip=bad).fit(X, y, task=task, sequence=sequence)
