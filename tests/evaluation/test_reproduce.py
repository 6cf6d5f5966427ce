"""skprospective.evaluation.reproduce: the verdict rule, the report end to end, its JSON,
the closed-loop section, skipped datasets, and the HTML in a real headless browser."""

import re
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

from skprospective.evaluation import ReproduceResult, reproduce
from skprospective.evaluation._report import TITLE, add_figures, render_html
from skprospective.evaluation._reproduce import (
    CLAIMS,
    VERDICTS,
    _closed_loop,
    _load_datasets,
    _make_config,
    closed_loop_sections,
    decide_verdict,
    paired_comparison,
    section_verdict,
)


def _series(values):
    return pd.Series(np.asarray(values, dtype=float), index=[str(i) for i in range(len(values))])


# ----------------------------------------------------------------------------- the rule


def test_rule_holds_when_significant_in_the_claimed_direction():
    base = _series(np.linspace(0.85, 0.95, 10))
    row = paired_comparison(base + [0.02, 0.03, 0.01, 0.02, 0.025, 0.015, 0.02, 0.03, 0.01,
                                    0.02], base)
    assert row["n"] == 10 and row["p"] < 0.01 and row["mean_diff"] > 0
    assert row["verdict"] == "holds"


def test_rule_does_not_hold_when_significant_the_other_way():
    base = _series(np.linspace(0.85, 0.95, 10))
    row = paired_comparison(base - 0.02 - 0.001 * np.arange(10), base)
    assert row["p_corrected"] < 0.05 and row["mean_diff"] < 0
    assert row["verdict"] == "does not hold"


def test_rule_does_not_hold_when_the_interval_excludes_the_smallest_effect():
    base = _series(np.linspace(0.85, 0.95, 10))
    tiny = [0.001, -0.001, 0.002, 0.0, -0.002, 0.001, 0.0015, -0.0005, 0.001, 0.0]
    row = paired_comparison(base + tiny, base)
    assert row["p_corrected"] >= 0.05  # not significant either way ...
    assert row["ci_high"] < 0.005  # ... but a benefit of 0.005 R² is excluded
    assert row["verdict"] == "does not hold"


def test_rule_inconclusive_when_the_data_allow_both():
    base = _series(np.linspace(0.85, 0.95, 6))
    row = paired_comparison(base + [0.05, -0.04, 0.03, -0.02, 0.06, -0.01], base)
    assert row["p_corrected"] >= 0.05 and row["ci_high"] > 0.005
    assert row["verdict"] == "inconclusive"


def test_rule_bonferroni_can_turn_holds_into_inconclusive():
    base = _series(np.linspace(0.85, 0.95, 7))
    better = base + 0.03 + 0.001 * np.arange(7)
    assert paired_comparison(better, base)["verdict"] == "holds"  # p = 2/128
    row = paired_comparison(better, base, n_comparisons=4)
    assert row["p_corrected"] == pytest.approx(4 * 2 / 2 ** 7)
    assert row["verdict"] == "inconclusive"
    assert row["min_p_corrected"] == pytest.approx(4 * 2 / 2 ** 7)


def test_rule_orientation_for_lower_is_better_scores():
    # Lyapunov exponents / forgetting ratios: the claimed-better model has lower values.
    worse = _series(np.linspace(1.0, 2.0, 10))
    row = paired_comparison(worse - 0.3, worse, higher_is_better=False, min_effect=0.0)
    assert row["mean_diff"] == pytest.approx(0.3) and row["verdict"] == "holds"
    row = paired_comparison(worse + 0.3, worse, higher_is_better=False, min_effect=0.0)
    assert row["verdict"] == "does not hold"


def test_rule_functions_directly():
    assert decide_verdict(0.02, 0.03, 0.01) == "holds"
    assert decide_verdict(-0.02, -0.01, 0.04) == "does not hold"
    assert decide_verdict(0.001, 0.0049, 0.9) == "does not hold"
    assert decide_verdict(0.001, 0.0051, 0.9) == "inconclusive"
    assert decide_verdict(0.01, np.nan, np.nan) == "inconclusive"  # one pair: no interval
    assert section_verdict(["holds", "holds"]) == "holds"
    assert section_verdict(["holds", "inconclusive"]) == "inconclusive"
    assert section_verdict(["holds", "inconclusive", "does not hold"]) == "does not hold"
    assert section_verdict(["not run"]) == "inconclusive"


def test_identical_models_do_not_hold():
    scores = _series(np.linspace(0.8, 0.9, 5))
    assert paired_comparison(scores, scores.copy())["verdict"] == "does not hold"


# ----------------------------------------------------------------------------- end to end


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """The whole report on the private tiny configuration (2 seeds, 2 tasks, 1 epoch), with
    a --data-dir that holds none of the other datasets."""
    out = tmp_path_factory.mktemp("report")
    empty = tmp_path_factory.mktemp("no-datasets")
    result = reproduce("full", data_dir=empty, out=out, n_jobs=1, progress=False,
                       command="pytest", config={"preset": "tiny",
                                                 "datasets": ("opencap", "epic5", "cmu",
                                                              "hamner")})
    return result, out


def test_report_files_and_sections(report):
    result, out = report
    for name in ("report.html", "report.md", "results.json"):
        assert (out / name).stat().st_size > 0
    pngs = sorted((out / "figures").glob("*.png"))
    assert len(pngs) >= 8
    assert set(result.figures.values()) == set(pngs)
    numbers = {s.number for s in result.sections}
    assert numbers == {c.number for c in CLAIMS}
    opencap = {s.key: s for s in result.sections if s.dataset == "opencap"}
    assert {"ablation", "strategies", "augmentation", "forgetting", "robustness", "probes",
            "lyapunov", "floor", "shift"} <= set(opencap)
    for key, section in opencap.items():
        assert section.status == "done", (key, section.reason)
        assert section.verdict in VERDICTS
        assert set(section.comparisons["verdict"]) <= {*VERDICTS, "not run"}
    assert len(opencap["ablation"].comparisons) == 12
    assert len(opencap["strategies"].comparisons) == 6
    # Two tasks cannot give a trend: reported, not an error.
    assert opencap["shift"].comparisons["verdict"].tolist() == ["not run"]
    table = opencap["ablation"].tables["r2_per_task"]
    assert set(table["task"]) == {"walking", "walking_toe_in", "mean over tasks"}
    assert (table["n"] == 2).all()  # two seeds per cell


def test_missing_datasets_are_skipped_with_the_reason(report):
    result, _ = report
    records = {d["name"]: d for d in result.datasets}
    for name in ("epic5", "cmu", "hamner"):
        assert records[name]["status"] == "skipped"
        assert "not found" in records[name]["reason"]
        assert records[name]["licence"]
        sections = [s for s in result.sections if s.dataset == name]
        assert sections and all(s.status == "skipped" for s in sections)
    closed = [s for s in result.sections if s.key == "closed_loop"]
    assert [s.status for s in closed] == ["skipped"]


def test_provenance(report):
    result, _ = report
    p = result.provenance
    for key in ("code_revision", "packages", "cpu_count", "jobs", "date", "wall_seconds",
                "section_seconds", "command", "load_average", "python", "platform"):
        assert key in p
    assert p["command"] == "pytest"
    assert p["packages"]["torch"] and p["packages"]["skprospective"]
    assert set(p["section_seconds"]) == {c.key for c in CLAIMS}
    assert result.config["seeds"] == [0, 1] and result.config["max_epochs"] == 1
    assert p["full_estimate"]["wall_seconds"] > 0


def test_html_is_self_contained(report):
    _, out = report
    text = (out / "report.html").read_text()
    assert f"<h1>{TITLE}</h1>" in text
    assert len(re.findall(r'<img [^>]*src="data:image/png;base64,', text)) >= 8
    assert "<script" not in text.lower()
    assert not re.search(r'(src|href)="(https?:)?//', text)
    for verdict_word in ("holds", "inconclusive"):
        assert verdict_word in text
    md = (out / "report.md").read_text()
    assert md.startswith(f"# {TITLE}") and "](figures/" in md


def test_results_json_round_trip(report):
    result, out = report
    loaded = ReproduceResult.load(out / "results.json")
    assert [s.key for s in loaded.sections] == [s.key for s in result.sections]
    for a, b in zip(result.sections, loaded.sections, strict=True):
        assert (a.status, a.verdict, a.dataset, a.reason) == (b.status, b.verdict, b.dataset,
                                                             b.reason)
        pd.testing.assert_frame_equal(a.comparisons.reset_index(drop=True), b.comparisons,
                                      check_dtype=False)
        assert a.tables.keys() == b.tables.keys()
        for name in a.tables:
            pd.testing.assert_frame_equal(a.tables[name].reset_index(drop=True),
                                          b.tables[name], check_dtype=False)
        assert a.figures == b.figures and a.layouts == b.layouts
    pd.testing.assert_frame_equal(result.verdicts, loaded.verdicts, check_dtype=False)
    # A table rebuilt from the records: per-task mean over seeds of the final R².
    final = loaded.data["final_scores"]
    rebuilt = (final[(final["model"] == "prospective") & (final["metric"] == "r2")]
               .groupby("task")["value"].mean())
    table = loaded.tables["ablation/opencap/r2_per_task"]
    shown = table[table["model"] == "prospective"].set_index("task")["mean"]
    assert rebuilt.to_dict() == pytest.approx(shown.drop("mean over tasks").to_dict())
    assert loaded.figures.keys() == result.figures.keys()
    assert all(path.is_file() for path in loaded.figures.values())


# ----------------------------------------------------------------------------- closed loop


def _fake_closed_loop_frame():
    """Hand-made numbers in the shape closed_loop_study returns (not a model's output)."""
    rng = np.random.RandomState(0)
    rows = []
    effects = {"replay": 0.0, "none": -0.2,
               "prospective kinematic H10": 0.10, "matched noise kinematic H10": 0.10,
               "prospective g H1": -0.05, "matched noise g H1": -0.05}
    for sensing in ("onboard", "full"):
        for plant in ("nominal", "mismatched"):
            for seed in range(10):
                for task in ("walking", "squat"):
                    for model, effect in effects.items():
                        jitter = {"matched noise kinematic H10": 0.0005 * rng.randn(),
                                  "matched noise g H1": 0.08 * rng.randn()}.get(model, 0.0)
                        closed = 0.5 + effect + 0.01 * seed + jitter
                        rows.append({"sensing": sensing, "plant": plant, "model": model,
                                     "seed": seed, "task": task, "open_r2": 0.9,
                                     "closed_r2": closed, "closed_rmse": 10 * (1 - closed),
                                     "divergence_steps": 20})
    return pd.DataFrame(rows)


def test_closed_loop_section_verdicts_and_rendering(tmp_path):
    sections = closed_loop_sections(_fake_closed_loop_frame())
    assert [s.dataset for s in sections] == [
        "onboard sensing, nominal plant", "onboard sensing, mismatched plant",
        "full sensing, nominal plant", "full sensing, mismatched plant"]
    verdicts = sections[0].comparisons.set_index("comparison")["verdict"]
    assert verdicts.to_dict() == {
        "prospective kinematic H10 vs replay": "holds",
        "prospective kinematic H10 vs matched noise kinematic H10": "does not hold",
        "prospective g H1 vs replay": "does not hold",
        "prospective g H1 vs matched noise g H1": "inconclusive",
    }
    assert (sections[0].comparisons["m"] == 4).all()  # Bonferroni within the sub-section
    assert sections[0].verdict == "does not hold"
    table = sections[0].tables["closed_loop"]
    assert set(table["score"]) == {"open_r2", "closed_r2", "closed_rmse", "divergence_steps"}
    (tmp_path / "figures").mkdir()
    for s in sections:
        add_figures(s, tmp_path)
        assert s.figures and (tmp_path / s.figures[0]["file"]).is_file()
    result = ReproduceResult(sections=sections, runs=pd.DataFrame(
        columns=["kind", "dataset", "stream", "model", "seed", "status", "error", "seconds"]),
        config=_make_config("quick", 2, None).__dict__ | {"defaults": {}}, provenance={},
        datasets=[], out=tmp_path)
    text = render_html(result, tmp_path)
    assert "prospective kinematic H10 vs replay" in text and "onboard sensing" in text
    assert 'class="v v-does-not-hold"' in text


def test_missing_closed_loop_study_is_skipped(monkeypatch):
    from skprospective import evaluation

    monkeypatch.delattr(evaluation, "closed_loop_study", raising=False)
    [section] = _closed_loop(None, _make_config("quick", 3, None))
    assert section.status == "skipped" and "closed_loop_study" in section.reason


def test_quick_lists_other_datasets_as_not_part_of_it(tmp_path):
    config = _make_config("quick", 3, {"datasets": ()})
    streams, records = _load_datasets(config, tmp_path, "quick")
    assert streams == {}
    assert [r["name"] for r in records] == ["opencap", "epic5", "epic10", "cmu", "hamner"]
    reasons = {r["name"]: r["reason"] for r in records}
    assert all("not part of --quick" in reasons[n] for n in ("opencap", "epic5", "cmu",
                                                             "hamner"))
    assert "same EPIC recording" in reasons["epic10"]


def test_a_real_shared_dataset_is_loaded_with_its_licence(shared_datasets):
    config = _make_config("full", 1, {"preset": "tiny", "datasets": ("epic5",)})
    streams, records = _load_datasets(config, shared_datasets, "full")
    record = {r["name"]: r for r in records}["epic5"]
    assert record["status"] == "used" and record["licence"].startswith("no licence")
    assert list(streams) == ["epic5"] and len(record["tasks"]) == 2


def test_bad_arguments():
    with pytest.raises(ValueError, match="mode"):
        _make_config("medium", 3, None)
    with pytest.raises(ValueError, match="at least 1"):
        _make_config("quick", 0, None)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        reproduce("quick", data_dir="/no/such/folder", progress=False)


# ----------------------------------------------------------------------------- the browser


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("no chromium: apt-get install -y chromium")


def test_report_in_a_headless_browser(report, tmp_path):
    from PIL import Image

    _, out = report
    browser = _chromium()
    png = tmp_path / "report.png"
    height = 3000  # the title, the verdict table and the overview figure
    subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                    "--no-first-run", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync",
                    f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={png}",
                    f"--window-size=1280,{height}", (out / "report.html").resolve().as_uri()],
                   check=True, capture_output=True, timeout=120)
    image = np.asarray(Image.open(png).convert("RGB")).astype(int)
    assert image.shape[:2] == (height, 1280)
    ink = image.min(axis=2) < 245
    assert ink.mean() > 0.03  # not blank
    # The title: dark text across the top of the page.
    top = image[:90].min(axis=2) < 90
    assert top.sum() > 400 and np.ptp(np.flatnonzero(top.any(axis=0))) > 500
    # At least one figure: a figure-sized block with many strongly coloured pixels (the
    # models' lines and markers; text and table shading are grey or pale).
    colourful = (image.max(axis=2) - image.min(axis=2)) > 80
    h, w = 240, 320
    best = max(colourful[y:y + h, x:x + w].sum() for y in range(0, height - h, 60)
               for x in range(0, 1280 - w, 80))
    assert best > 300
