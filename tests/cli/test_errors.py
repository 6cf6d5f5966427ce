"""Every sub-command fails cleanly: one line on stderr starting ``skprospective: error:``,
exit code 2 for usage errors and 1 for failures while running, no traceback (unless
``--debug``); ``--version``, ``python -m skprospective`` and help text for every option."""

import argparse
import pickle
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import torch

import skprospective
from skprospective import save_model
from skprospective.cli import CommandError, UsageError, build_parser, main
from tests.helpers import incremental

LIMITS = ["--lower", "0,-5", "--upper", "60,15", "--max-rate", "300,200"]


class Opaque:
    """Any class: torch.load(weights_only=True) refuses to unpickle it."""


@pytest.fixture(scope="module")
def files(series, tmp_path_factory):
    from skprospective.deploy import export_model

    root = tmp_path_factory.mktemp("cli")
    X, y = series
    named = pd.DataFrame(X, columns=["imu_x", "imu_y", "imu_z"])  # a model with column names
    model = incremental()
    model.partial_fit(named[:200], y[:200], task="walk")
    model.partial_fit(named[200:], y[200:], task="stairs")
    save_model(model, root / "model.skp")
    # A .pt2 artifact (exports in a few seconds less than ONNX; what the command does with
    # an artifact's metadata is the same; tests/cli/test_stream.py streams an ONNX one).
    export_model(model, root / "model.pt2", format="pt2")
    X = X[:80]
    pd.DataFrame(X, columns=["imu_x", "imu_y", "imu_z"]).to_csv(root / "walk.csv", index=False)
    pd.DataFrame(X[:, :2], columns=["imu_x", "imu_y"]).to_csv(root / "short.csv", index=False)
    np.save(root / "walk.npy", X)
    torch.save({"a": Opaque()}, root / "opaque.pt")  # pickled object: weights_only refuses
    torch.save({"weights": torch.zeros(3)}, root / "state.pt")  # plain, not a model
    (root / "random.bin").write_bytes(bytes(range(256)) * 4)
    (root / "empty.skp").write_bytes(b"")
    with open(root / "pickle.pkl", "wb") as f:
        pickle.dump({"x": 1}, f)
    (root / "folder.skp").mkdir()
    return root


def one_error_line(capsys, code, expected_code, *needles):
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == expected_code, err
    assert len(lines) == 1, err
    assert lines[0].startswith("skprospective: error: "), err
    assert "Traceback" not in err
    assert "weights_only" not in err.lower() and "weights only" not in err.lower(), err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def stream(files, model, data="walk.csv", *extra):
    return ["stream", "--model", str(files / model), "--data", str(files / data),
            "--task", "walk", "--rate", "500", "--duration", "0.05", *LIMITS, *extra]


@pytest.mark.parametrize("model, needles", [
    ("missing.skp", ["cannot read --model", "No such file"]),
    ("folder.skp", ["cannot read --model", "Is a directory"]),
    ("opaque.pt", ["is not an skprospective model file", "refuses to unpickle"]),
    ("state.pt", ["is not an skprospective model file"]),
    ("random.bin", ["is not a model file", "or a device artifact"]),
    ("empty.skp", ["is not a model file"]),
    ("pickle.pkl", ["is not a model file"]),
    ("walk.npy", ["is not a model file"]),
    ("walk.csv", ["is not a model file"]),
])
def test_stream_refuses_what_is_not_a_model_or_artifact(files, capsys, model, needles):
    code = main(stream(files, model))
    one_error_line(capsys, code, 1, *needles)


@pytest.mark.parametrize("model", ["model.skp", "model.pt2"])
@pytest.mark.parametrize("argv, expected, needles", [
    (["--data", "short.csv"], 1, ["lacks 1 of the model's 3 feature column(s): imu_z"]),
    (["--data", "nothing.csv"], 1, ["nothing.csv", "No such file"]),
    (["--data", "walk.parquet"], 1, [".npy or .csv"]),
    (["--task", "run"], 1, ["Unknown task", "run"]),
    (["--upper", "600,15"], 1, ["leaves the DBC range"]),
    (["--lower", "5,20", "--upper", "1,10"], 1, ["lower"]),
    (["--signals", "NoSuchSignal,AnkleAngle"], 1, ["NoSuchSignal"]),
    (["--message", "Nope"], 1, ["--message 'Nope' is not in the DBC"]),
    (["--dbc", "random.bin"], 1, ["is not a readable DBC file"]),
    (["--dbc", "nothing.dbc"], 1, ["nothing.dbc", "No such file"]),
    (["--interface", "nosuchbus"], 1, ["cannot open the CAN bus (--interface nosuchbus"]),
    (["--log", "no/such/folder/run.blf"], 1, ["run.blf", "No such file"]),
    (["--lower", "abc"], 2, ["--lower", "expected a number"]),
    (["--threads", "0"], 2, ["--threads", "at least 1"]),
    (["--rate", "-5"], 2, ["--rate", "positive"]),
    (["--on-timeout", "explode"], 2, ["invalid choice"]),
    (["--bogus"], 2, ["unrecognized arguments: --bogus"]),
])
def test_stream_errors(files, capsys, model, argv, expected, needles):
    base = stream(files, model)
    for option in argv:  # later options override: argparse keeps the last value
        if option.startswith("--") and option in base and option != "--bogus":
            i = base.index(option)
            del base[i:i + 2]
    argv = [str(files / a) if a.endswith((".csv", ".parquet", ".bin", ".dbc", ".blf")) else a
            for a in argv]
    code = main(base + argv)
    one_error_line(capsys, code, expected, *needles)


def test_required_options_and_commands_are_usage_errors(capsys):
    one_error_line(capsys, main([]), 2, "required: <command>")
    one_error_line(capsys, main(["fly"]), 2, "invalid choice: 'fly'")
    one_error_line(capsys, main(["stream", "--data", "x.csv"]), 2, "stream:", "required")
    one_error_line(capsys, main(["export", "--model", "m.skp"]), 2, "export:", "--out")


@pytest.mark.parametrize("argv, expected, needles", [
    (["--model", "missing.skp"], 1, ["cannot read --model", "No such file"]),
    (["--model", "model.pt2"], 1, ["is a device artifact (pt2), not a model file"]),
    (["--model", "opaque.pt"], 1, ["is not an skprospective model file"]),
    (["--model", "model.skp", "--task", "run"], 1, ["Unknown task(s) ['run']"]),
    (["--model", "model.skp", "--out", "no/such/folder/x.onnx"], 1, ["No such file"]),
    (["--model", "model.skp", "--format", "tflite"], 2, ["--format", "invalid choice"]),
    (["--model", "model.skp", "--sampling-rate", "0"], 2, ["--sampling-rate", "positive"]),
    (["--model", "model.skp", "--output-names", "a,b,c"], 1, ["output_names has 3"]),
])
def test_export_errors(files, capsys, tmp_path, argv, expected, needles):
    argv = [str(files / a) if a.endswith((".skp", ".pt2", ".pt")) else a for a in argv]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "x.onnx")]
    else:
        i = argv.index("--out") + 1
        argv[i] = str(tmp_path / argv[i])
    code = main(["export", *argv])
    one_error_line(capsys, code, expected, *needles)


def test_export_writes_an_artifact_the_stream_command_reads(files, capsys, tmp_path, channel):
    out = tmp_path / "stairs.pt2"
    assert main(["export", "--model", str(files / "model.skp"), "--out", str(out), "--task",
                 "stairs", "--units", "deg", "--sampling-rate", "100"]) == 0
    assert "wrote" in capsys.readouterr().out and out.stat().st_size < 200_000
    argv = ["stream", "--model", str(out), "--data", str(files / "walk.npy"), "--rate", "500",
            "--channel", channel, *LIMITS]
    assert main(argv) == 0  # one task: no --task needed
    one_error_line(capsys, main([*argv, "--task", "walk"]), 1, "Unknown task 'walk'",
                   "['stairs']")


def test_a_seed_ensemble_exports_and_streams_from_its_artifact(series, capsys, tmp_path,
                                                               channel):
    from skprospective import SeedEnsembleRegressor

    X, y = series
    ensemble = SeedEnsembleRegressor(incremental(), n_members=2, random_state=0)
    ensemble.partial_fit(X[:200], y[:200], task="walk")
    ensemble.partial_fit(X[200:], y[200:], task="stairs")
    save_model(ensemble, tmp_path / "ensemble.skp")
    np.save(tmp_path / "walk.npy", X[:200])
    argv = ["--data", str(tmp_path / "walk.npy"), "--rate", "500", "--channel", channel,
            "--task", "walk", *LIMITS]
    code = main(["stream", "--model", str(tmp_path / "ensemble.skp"), *argv])
    one_error_line(capsys, code, 1, "SeedEnsembleRegressor", "skprospective export")
    out = tmp_path / "ensemble.pt2"
    assert main(["export", "--model", str(tmp_path / "ensemble.skp"), "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert main(["stream", "--model", str(out), *argv]) == 0


def test_demo_errors_are_one_line(capsys):
    code = main(["demo", "--window", "0"])
    one_error_line(capsys, code, 1, "window")
    one_error_line(capsys, main(["demo", "--window", "many"]), 2, "--window", "invalid int")


@pytest.mark.parametrize("error, expected, text", [
    (CommandError("the report folder is full"), 1, "the report folder is full"),
    (UsageError("--seeds: must be at least 1"), 2, "--seeds: must be at least 1"),
    (ValueError("bad value\nsecond line"), 1, "bad value"),
    (FileNotFoundError(2, "No such file or directory", "data/x.csv"), 1,
     "cannot access data/x.csv: No such file or directory"),
    (ImportError("onnxruntime is missing"), 1, "onnxruntime is missing"),
    (RuntimeError("boom"), 1, "unexpected RuntimeError: boom (run with --debug"),
])
def test_a_sub_command_can_raise_and_main_reports_one_line(monkeypatch, capsys, error,
                                                            expected, text):
    """How ``reproduce`` (or any sub-command) relies on main: raise, main prints one line."""
    from skprospective.cli import _reproduce

    def fail(args):
        raise error

    monkeypatch.setattr(_reproduce, "run", fail)
    line = one_error_line(capsys, main(["reproduce"]), expected)
    assert line.startswith(f"skprospective: error: {text}"), line


def test_debug_shows_the_traceback(files, capsys):
    argv = stream(files, "missing.skp")
    assert main([*argv, "--debug"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and err.strip().splitlines()[-1].startswith(
        "skprospective: error: cannot read --model")
    assert main(["--debug", *argv]) == 1
    assert "Traceback" in capsys.readouterr().err


def test_version_and_python_dash_m(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out.strip() == f"skprospective {skprospective.__version__}"
    proc = subprocess.run([sys.executable, "-m", "skprospective", "--version"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip().endswith(skprospective.__version__)


def test_a_real_process_fails_with_one_line(files):
    proc = subprocess.run([sys.executable, "-m", "skprospective", *stream(files, "opaque.pt")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines() == [
        f"skprospective: error: --model {files / 'opaque.pt'} is not an skprospective model "
        "file: it holds Python objects other than plain values and tensors, which load_model "
        "refuses to unpickle."]


def _parsers(parser):
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from _parsers(sub)


def test_every_option_of_every_sub_command_has_help():
    parser = build_parser()
    commands = {p.prog for p in _parsers(parser)}
    assert {"skprospective demo", "skprospective export", "skprospective reproduce",
            "skprospective stream"} <= commands
    missing = [f"{p.prog} {'/'.join(a.option_strings) or a.dest}"
               for p in _parsers(parser) for a in p._actions
               if not isinstance(a, argparse._SubParsersAction)
               and a.help is not argparse.SUPPRESS and not (a.help or "").strip()]
    assert not missing, f"options without help text: {missing}"


@pytest.mark.parametrize("command", ["demo", "export", "reproduce", "stream"])
def test_help_works(command, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([command, "--help"])
    assert exit_.value.code == 0 and "usage: skprospective " + command in capsys.readouterr().out
