"""Every benchmark folder: one entry script ``run.py`` whose ``--help`` works, results named
``results.json`` / ``results.md``, and a row in ``benchmarks/README.md``."""

import pytest

from tests.benchmarks.helpers import BENCHMARKS, load_script

FOLDERS = sorted(p for p in BENCHMARKS.iterdir() if p.is_dir() and not p.name.startswith((".", "_")))
#: Files beside the results that are not results: the folder's own notes, the strategy
#: benchmark's cross-run summary and rerun script, the reproduction's report, figures.
OTHER = {"README.md", "summary.md", "rerun_all.sh", "report.md"}


def test_there_are_benchmark_folders():
    assert len(FOLDERS) >= 9


@pytest.mark.parametrize("folder", FOLDERS, ids=lambda p: p.name)
def test_one_entry_script_and_one_results_name(folder):
    scripts = sorted(p.name for p in folder.glob("**/*.py"))
    assert scripts == ["run.py"], folder
    for path in folder.glob("**/*"):
        if path.is_file() and path.suffix in {".json", ".md", ".sh"}:
            assert path.name in {"results.json", "results.md"} | OTHER, path
    assert any(folder.glob("**/results.md")), folder


@pytest.mark.parametrize("folder", FOLDERS, ids=lambda p: p.name)
def test_the_index_has_a_row_per_folder(folder):
    index = (BENCHMARKS / "README.md").read_text()
    assert f"| [`{folder.name}/`]({folder.name}/" in index, folder.name
    assert f"python benchmarks/{folder.name}/run.py" in index, folder.name


@pytest.mark.parametrize("folder", FOLDERS, ids=lambda p: p.name)
def test_help_works(folder, capsys):
    module = load_script(folder.name)  # imports cleanly, runs nothing
    with pytest.raises(SystemExit) as exit_:
        module.main(["--help"])
    assert exit_.value.code == 0
    assert "usage:" in capsys.readouterr().out
