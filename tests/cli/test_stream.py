import argparse
import json
import types

import can
import numpy as np
import pandas as pd
import pytest

from skprospective import save_model
from skprospective.cli import main
from skprospective.cli._stream import read_samples, register, resolve_task
from skprospective.deploy import CANReceiver


@pytest.fixture(scope="module")
def model_file(knee_ankle_model, tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "knee_ankle.skp"
    save_model(knee_ankle_model, path)
    return path


@pytest.fixture(scope="module")
def artifact_file(knee_ankle_model, tmp_path_factory):
    from skprospective.deploy import export_model

    path = tmp_path_factory.mktemp("artifact") / "knee_ankle.bin"  # the name says nothing
    export_model(knee_ankle_model, path)
    return path


@pytest.mark.parametrize("which", ["model", "artifact"])
def test_stream_command_end_to_end(model_file, artifact_file, series, channel, tmp_path,
                                   capsys, which):
    X = series[0].copy()
    X[30:35] = np.nan
    data = tmp_path / "walk.csv"
    pd.DataFrame(X, columns=["imu_x", "imu_y", "imu_z"]).to_csv(data, index=False)
    log, summary = tmp_path / "run.blf", tmp_path / "summary.json"
    path = model_file if which == "model" else artifact_file
    argv = ["stream", "--model", str(path), "--data", str(data), "--task", "stairs",
            "--rate", "500", "--duration", "0.3", "--interface", "virtual",
            "--channel", channel, "--lower", "0,-5", "--upper", "60,15",
            "--max-rate", "300,200", "--initial", "30,0", "--on-timeout", "ramp",
            "--log", str(log), "--json", str(summary)]
    with CANReceiver(channel=channel) as rx:
        assert main(argv) == 0
        frames = rx.receive_all(timeout=0.2)
    captured = capsys.readouterr()
    out = captured.out
    assert captured.err == ""
    assert "frames sent" in out and "latency" in out and "bus errors" in out
    report = json.loads(summary.read_text())
    assert report["ticks"] + report["skipped_ticks"] == 150  # 0.3 s at 500 Hz
    assert report["frames_sent"] == len(frames) == len(list(can.LogReader(log)))
    values = np.array([f.values for f in frames])
    assert np.all(values >= [0, -5]) and np.all(values <= [60, 15])
    assert report["limiter"]["non_finite"][0] > 0


def test_register_adds_the_stream_subcommand(model_file):
    parser = argparse.ArgumentParser(prog="skprospective")
    sub = parser.add_subparsers(dest="command", required=True)
    register(sub)
    args = parser.parse_args(["stream", "--model", str(model_file), "--data", "x.npy",
                              "--lower", "-5", "--upper", "10", "--max-rate", "100"])
    assert args.rate == 200 and args.interface == "virtual" and args.watchdog == 0.1
    assert args.lower == -5.0 and callable(args.func)
    assert args.mode_period == 0.03  # the switcher's default; 0: every sample
    common = ["stream", "--model", "m", "--data", "d.npy", "--lower", "0", "--upper", "1",
              "--max-rate", "1"]
    assert parser.parse_args([*common, "--mode-period", "0"]).mode_period == 0.0
    with pytest.raises(SystemExit):
        parser.parse_args([*common, "--mode-period", "-0.05"])
    with pytest.raises(SystemExit):  # joint limits are mandatory
        parser.parse_args(["stream", "--model", "m", "--data", "d.npy"])


def test_read_samples(tmp_path):
    X = np.arange(12.0).reshape(4, 3)
    np.save(tmp_path / "x.npy", X)
    np.testing.assert_array_equal(read_samples(tmp_path / "x.npy"), X)
    pd.DataFrame({"b": X[:, 1], "t": [0, 1, 2, 3], "a": X[:, 0]}).to_csv(tmp_path / "x.csv",
                                                                        index=False)
    named = types.SimpleNamespace(feature_names_in_=np.array(["a", "b"]), n_features_in_=2)
    np.testing.assert_array_equal(read_samples(tmp_path / "x.csv", named), X[:, :2])
    with pytest.raises(ValueError, match="lacks"):
        read_samples(tmp_path / "x.csv", types.SimpleNamespace(feature_names_in_=["c"]))
    with pytest.raises(ValueError, match=r"\(n_samples, 2\)"):
        read_samples(tmp_path / "x.npy", types.SimpleNamespace(n_features_in_=2))
    np.save(tmp_path / "obj.npy", np.array([{"a": 1}], dtype=object))
    with pytest.raises(ValueError, match="refuses to unpickle"):  # object arrays are refused
        read_samples(tmp_path / "obj.npy")
    with pytest.raises(ValueError, match=".npy or .csv"):
        read_samples(tmp_path / "x.parquet")


def test_task_labels_from_the_command_line():
    est = types.SimpleNamespace(tasks_=[0, 1, "2"])
    assert resolve_task(est, "1") == 1
    assert resolve_task(est, "2") == "2"
    assert resolve_task(est, None) is None
    assert resolve_task(est, "run") == "run"  # left for StreamingPredictor to refuse


def test_negative_limit_lists_need_equals():
    parser = argparse.ArgumentParser(prog="skprospective")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["stream", "--model", "m", "--data", "d.npy", "--lower=-5,-25",
                              "--upper", "-1", "--max-rate", "100,50"])
    assert args.lower == [-5.0, -25.0] and args.upper == -1.0 and args.max_rate == [100.0, 50.0]


def test_trace_still_works_with_a_deprecation_warning(model_file, series, channel, tmp_path,
                                                       capsys):
    np.save(tmp_path / "x.npy", series[0][:60])
    argv = ["stream", "--model", str(model_file), "--data", str(tmp_path / "x.npy"), "--task",
            "walk", "--rate", "500", "--channel", channel, "--lower", "0,-5", "--upper",
            "60,15", "--max-rate", "300,200", "--trace"]
    assert main(argv) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("skprospective: warning: --trace is deprecated")


@pytest.mark.parametrize("which, period", [("model", "0"), ("artifact", "0"),
                                           ("model", "0.01"), ("artifact", "0.01")])
def test_stream_task_free_sends_the_recognised_mode(model_file, artifact_file, series,
                                                    channel, tmp_path, capsys, which,
                                                    period):
    data = tmp_path / "walk.npy"
    np.save(data, series[0])
    path = model_file if which == "model" else artifact_file
    argv = ["stream", "--model", str(path), "--data", str(data), "--task", "auto",
            "--mode-dwell", "0.02", *(["--mode-period", period] if period else []),
            "--rate", "500", "--duration", "0.2",
            "--channel", channel, "--lower", "0,-5", "--upper", "60,15",
            "--max-rate", "300,200"]
    with CANReceiver(channel=channel, modes=["walk", "stairs"]) as rx:
        assert main(argv) == 0
        frames = rx.receive_all(timeout=0.2)
    assert capsys.readouterr().err == ""
    assert frames and all(f.mode_label in ("walk", "stairs") for f in frames)
    assert all(0.0 <= f.confidence <= 1.0 for f in frames)


def test_stream_task_free_errors_are_one_line(knee_ankle_model, series, tmp_path, capsys):
    from skprospective.deploy import export_model

    fixed = tmp_path / "fixed.pt2"
    export_model(knee_ankle_model, fixed, format="pt2", recognizer=False)
    data = tmp_path / "walk.npy"
    np.save(data, series[0])
    common = ["--data", str(data), "--lower", "0,-5", "--upper", "60,15",
              "--max-rate", "300,200", "--duration", "0.05"]
    assert main(["stream", "--model", str(fixed), "--task", "auto", *common]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "exported without" in err
    model = tmp_path / "m.skp"
    save_model(knee_ankle_model, model)
    assert main(["stream", "--model", str(model), "--task", "auto", "--mode-dwell", "-1",
                 *common]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "dwell" in err
    assert main(["stream", "--model", str(model), "--task", "auto", "--mode-period", "-0.05",
                 *common]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--mode-period: must be 0 or a positive number" in err


def test_stream_task_free_with_one_joint_and_one_max_rate(tmp_path, capsys):
    """One ``--max-rate`` value is a float, not a list: the switch still takes it."""
    from tests.deploy.test_task_free_streaming import two_modes
    from tests.helpers import incremental

    (X_walk, y_walk), (X_fast, y_fast) = two_modes()
    est = incremental(recognizer_epochs=5)
    # The knee only: one output, one joint.
    est.partial_fit(X_walk[:300], np.asarray(y_walk)[:300, 0], task="walk")
    est.partial_fit(X_fast[:300], np.asarray(y_fast)[:300, 0], task="fast")
    save_model(est, tmp_path / "one.skp")
    np.save(tmp_path / "x.npy", np.vstack([X_walk[300:340], X_fast[300:340]]))
    argv = ["stream", "--model", str(tmp_path / "one.skp"), "--data", str(tmp_path / "x.npy"),
            "--task", "auto", "--lower", "-90", "--upper", "90", "--max-rate", "400",
            "--signals", "KneeAngle", "--rate", "500", "--duration", "0.1"]
    assert main(argv) == 0, capsys.readouterr().err


@pytest.mark.parametrize("text, expected", [("0", 0.0), ("0.00", 0.0), ("0e0", 0.0),
                                            ("-0", 0.0), ("0.05", 0.05)])
def test_mode_period_reads_every_spelling_of_zero(text, expected):
    parser = argparse.ArgumentParser(prog="skprospective")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["stream", "--model", "m", "--data", "d.npy", "--lower", "0",
                              "--upper", "1", "--max-rate", "1", "--mode-period", text])
    assert args.mode_period == expected
