"""The ``skprospective reproduce`` command: one-line errors, and a tiny run end to end."""

import json
import subprocess
import sys

import pytest

from skprospective.cli import main


@pytest.mark.parametrize("argv, message", [
    (["--quick", "--full"], "not allowed with argument --quick"),
    (["--seeds", "0"], "--seeds: must be at least 1"),
    (["--seeds", "three"], "--seeds: expected a whole number"),
    (["--jobs", "0"], "--jobs: must be at least 1"),
    (["--data-dir", "/no/such/folder"], "--data-dir /no/such/folder does not exist"),
])
def test_errors_are_one_line(argv, message, capsys):
    assert main(["reproduce", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("skprospective: error: ")
    assert message in err and "Traceback" not in err


def test_out_that_is_a_file_is_an_error(tmp_path, capsys):
    target = tmp_path / "taken"
    target.write_text("x")
    assert main(["reproduce", "--out", str(target)]) == 2
    assert capsys.readouterr().err.startswith("skprospective: error: --out")


def test_errors_in_a_real_process_have_no_traceback():
    code = "import sys; from skprospective.cli import main; sys.exit(main())"
    proc = subprocess.run([sys.executable, "-c", code, "reproduce", "--quick", "--full"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "skprospective: error: reproduce: argument --full: not allowed with argument --quick "
        "(see 'skprospective reproduce --help')"]


def test_tiny_run_writes_the_report_quietly(tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["reproduce", "--preset", "tiny", "--seeds", "1", "--jobs", "1", "--out",
                 str(out), "-q"]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and "reproduce:" not in captured.err  # -q: no bar, no lines
    data = json.loads((out / "results.json").read_text())
    assert data["config"]["seeds"] == [0] and data["config"]["mode"] == "quick"
    assert "reproduce --quick --seeds 1" in data["provenance"]["command"]
    assert (out / "report.html").is_file() and any((out / "figures").glob("*.png"))


def test_verdict_table_has_one_line_per_section():
    import pandas as pd

    from skprospective.cli._reproduce import verdict_table
    from skprospective.evaluation import ReproduceResult
    from skprospective.evaluation._reproduce import CLAIM, _new_section, closed_loop_sections

    rows = [{"sensing": "onboard", "plant": "nominal", "model": m, "seed": s, "task": "walk",
             "open_r2": 0.9, "closed_r2": 0.5 + 0.01 * s, "closed_rmse": 3.0,
             "divergence_steps": 10}
            for m in ("replay", "prospective g H1", "matched noise g H1") for s in range(3)]
    sections = closed_loop_sections(pd.DataFrame(rows))
    sections.append(_new_section(CLAIM["floor"], "epic5", status="skipped",
                                 reason="needs --data-dir"))
    result = ReproduceResult(sections=sections, runs=pd.DataFrame(), config={},
                             provenance={}, datasets=[])
    lines = verdict_table(result).splitlines()
    assert lines[0].startswith("Verdicts") and lines[1].split()[:2] == ["§", "claim"]
    assert len(lines) == 3 + len(sections)
    assert "closed_loop" in lines[3] and "onboard sensing, nominal plant" in lines[3]
    assert lines[4].split()[1] == "floor" and lines[4].rstrip().endswith("needs --data-dir")
