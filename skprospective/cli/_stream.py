"""The ``skprospective stream`` sub-command: replay a recording through the deployment chain."""

import argparse
import json
import signal
from pathlib import Path

import numpy as np

from . import CommandError

_EPILOG = """\
Joint limits are mandatory: there is no default that is safe for every joint.
Per-joint values are comma-separated in signal order; write a list that starts
with a minus sign with "=", e.g. --lower=-5,-25 (argparse would take it for an option).

example:
  skprospective stream --model knee_ankle.skp --data walk.csv --task walk \\
      --signals KneeAngle,AnkleAngle --lower=0,-20 --upper 70,15 --max-rate 400,300 \\
      --rate 200 --interface virtual --log run.blf
"""


def register(subparsers):
    """Add the ``stream`` sub-command to an :mod:`argparse` ``subparsers`` object.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``ArgumentParser.add_subparsers()`` returned.

    Returns
    -------
    parser : argparse.ArgumentParser
        The ``stream`` parser; its default ``func`` runs the command.
    """
    p = subparsers.add_parser(
        "stream",
        help="replay a sensor recording through a model onto a CAN bus, with safety limits",
        description="Replay recorded sensor samples at a fixed rate through a saved model, "
        "the safety limiter and the CAN exporter, then print a timing and safety summary.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    io = p.add_argument_group("model and data")
    io.add_argument("--model", required=True,
                    help="a model file (skprospective.save_model) or a device artifact "
                    "(skprospective export: ONNX or .pt2), told apart by content")
    io.add_argument("--data", required=True,
                    help="sensor samples: .npy (2-D) or .csv with the model's feature columns")
    io.add_argument("--task", help="task (locomotion mode) head to use, or 'auto': the "
                    "model's mode recogniser chooses (frames carry the mode)")
    io.add_argument("--mode-dwell", type=float, default=0.1,
                    help="--task auto: seconds a new mode must stay confident before the "
                    "switch (default 0.1)")
    io.add_argument("--mode-threshold", type=float, default=0.8,
                    help="--task auto: recogniser probability a new mode needs (default 0.8)")
    io.add_argument("--mode-period", type=_non_negative_float, default=0.03,
                    help="--task auto: seconds between two runs of the recogniser (default "
                    "0.03; 0: every sample); an ONNX or saved model runs the heads alone in "
                    "between")
    io.add_argument("--trace", action="store_true",
                    help="deprecated: run a TorchScript-traced module (model files only); "
                    "export an artifact instead")
    io.add_argument("--threads", type=_positive_int, default=1,
                    help="torch / onnxruntime threads (default 1: lowest latency for one "
                    "sample)")

    loop = p.add_argument_group("loop")
    loop.add_argument("--rate", type=_positive_float, default=200.0,
                      help="loop rate in Hz (default 200)")
    loop.add_argument("--duration", type=_positive_float,
                      help="seconds to run (default: whole file)")

    lim = p.add_argument_group("safety limiter (degrees)")
    lim.add_argument("--lower", required=True, type=_floats, help="lower joint limit(s)")
    lim.add_argument("--upper", required=True, type=_floats, help="upper joint limit(s)")
    lim.add_argument("--max-rate", required=True, type=_floats, help="max speed(s) in deg/s")
    lim.add_argument("--neutral", type=_floats, help="neutral angle(s) (default 0 clipped)")
    lim.add_argument("--initial", type=_floats,
                     help="angle(s) the first command ramps from (default: neutral)")
    lim.add_argument("--watchdog", type=float, default=0.1,
                     help="seconds without a finite prediction before the watchdog acts "
                     "(default 0.1; 0 disables)")
    lim.add_argument("--on-timeout", choices=("hold", "ramp"), default="hold",
                     help="watchdog action: hold the command or ramp to neutral")

    bus = p.add_argument_group("CAN")
    bus.add_argument("--interface", default="virtual", help="python-can interface (virtual)")
    bus.add_argument("--channel", default="skprospective", help="python-can channel")
    bus.add_argument("--bitrate", type=int, help="bus bitrate, for interfaces that set it")
    bus.add_argument("--dbc", help="DBC file (default: the shipped joint_command.dbc)")
    bus.add_argument("--message", default="JointPositionCommand", help="DBC message name")
    bus.add_argument("--signals", type=_names,
                     help="comma-separated signal per model output (default: all angle "
                     "signals of the message)")
    bus.add_argument("--log", help="log every frame sent (.blf, .asc, .log, .csv)")
    bus.add_argument("--json", help="also write the summary as JSON to this file")
    p.set_defaults(func=run)
    return p


def run(args):
    """Run the ``stream`` sub-command from parsed ``args``; returns the exit code."""
    import torch

    from ..deploy import SafetyLimiter, run_stream

    torch.set_num_threads(args.threads)
    switcher = None
    if args.task == "auto":  # decisions over time at the loop's rate, no faster than the joint
        # One --max-rate is a float, several a list: the switch obeys the smallest.
        switcher = {"sample_rate": args.rate, "max_rate": float(np.min(args.max_rate)),
                    "dwell": args.mode_dwell, "threshold": args.mode_threshold,
                    "period": args.mode_period or None}
    predictor = load_predictor(args.model, args.task, trace=args.trace, threads=args.threads,
                               switcher=switcher)
    samples = read_samples(args.data, predictor)
    limiter = SafetyLimiter(
        args.lower, args.upper, args.max_rate, args.rate, neutral=args.neutral,
        initial=args.initial, watchdog_timeout=args.watchdog or None,
        on_timeout=args.on_timeout,
    )
    bus_kwargs = {} if args.bitrate is None else {"bitrate": args.bitrate}
    exporter = _open_exporter(args, bus_kwargs)
    previous = _stop_on_sigterm()
    try:
        with exporter:
            report = run_stream(predictor, limiter, exporter, samples, args.rate,
                                duration=args.duration)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    print(report)
    if args.json:
        Path(args.json).write_text(json.dumps(report.as_dict(), indent=2) + "\n")
    return 130 if report.interrupted else 0


def load_estimator(path):
    """The estimator of a :func:`~skprospective.save_model` file, or a one-line error.

    Parameters
    ----------
    path : str or path

    Returns
    -------
    estimator : fitted estimator

    Raises
    ------
    CommandError
        If the file is missing, unreadable, a device artifact or not a model file.
    """
    from ..estimators import load_model

    kind = _kind(path)
    if kind in ("onnx", "pt2", "torchscript"):
        raise CommandError(f"--model {path} is a device artifact ({kind}), not a model file: "
                           "this needs the file written by skprospective.save_model.")
    if kind != "model":
        raise CommandError(f"--model {path} is not a model file (skprospective.save_model) "
                           "or a device artifact (skprospective export).")
    try:
        return load_model(path)
    except ValueError as error:
        raise CommandError(f"--model {error}") from None


def load_predictor(path, task=None, *, trace=False, threads=1, switcher=None):
    """A :class:`~skprospective.deploy.StreamingPredictor` for a model file or an artifact.

    What ``path`` is comes from its content, not its name: a
    :func:`~skprospective.save_model` file runs the estimator's eager modules (or,
    deprecated, ``trace``), an ONNX artifact onnxruntime, a ``.pt2`` artifact its
    ``torch.export`` program; a TorchScript file (deprecated) still loads, with a
    warning.

    Parameters
    ----------
    path : str or path
    task : str, default=None
        The task, as text (matched against the labels' text, so ``"1"`` finds ``1``),
        or ``"auto"``: the model's mode recogniser chooses.
    trace : bool, default=False
    threads : int, default=1
    switcher : dict, default=None
        :class:`~skprospective.deploy.ModeSwitcher` arguments for ``task="auto"``.

    Returns
    -------
    predictor : StreamingPredictor

    Raises
    ------
    CommandError
        For a file that is missing, unreadable or of another kind, or an unknown task.
    """
    import warnings

    from ..deploy import StreamingPredictor

    kind = _kind(path)
    if kind == "model":
        estimator = load_estimator(path)
        if hasattr(estimator, "members_"):
            raise CommandError(f"--model {path} holds a {type(estimator).__name__}, which "
                               "streams from its artifact: write it with 'skprospective "
                               "export' and stream that file.")
        label = "auto" if task == "auto" else resolve_task(estimator, task)
        if trace:
            _warn("--trace is deprecated (TorchScript): export an artifact with "
                  "'skprospective export' and stream that instead")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            try:
                return StreamingPredictor(estimator, task=label, trace=trace,
                                          switcher=switcher)
            except ValueError as error:
                raise CommandError(f"--task: {error}") from None
    if kind not in ("onnx", "pt2", "torchscript"):
        raise CommandError(f"--model {path} is not a model file (skprospective.save_model) "
                           "or a device artifact (skprospective export).")
    if trace:
        _warn("--trace only applies to model files; ignored for a device artifact")
    if kind == "torchscript":
        _warn(f"{path} is a TorchScript file (deprecated): export an artifact with "
              "'skprospective export' instead")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        try:  # the messages name the file or the task (labels also match by text)
            return StreamingPredictor.from_artifact(path, task=task, threads=threads,
                                                    switcher=switcher)
        except ValueError as error:
            raise CommandError(str(error)) from None


def _kind(path):
    from ..deploy import file_kind

    try:
        return file_kind(path)
    except OSError as error:
        raise CommandError(f"cannot read --model {path}: {error.strerror or error}") from None


def _warn(message):
    import sys

    print(f"skprospective: warning: {message}", file=sys.stderr)


def _open_exporter(args, bus_kwargs):
    import can

    from ..deploy import CANExporter

    bus = f"the CAN bus (--interface {args.interface} --channel {args.channel})"
    import cantools

    from ..deploy import DEFAULT_DBC

    dbc = DEFAULT_DBC if args.dbc is None else args.dbc
    try:
        database = cantools.database.load_file(str(dbc))
    except OSError:
        raise
    except Exception as error:  # cantools' parse errors have no common base class
        text = str(error).strip().splitlines()[0] if str(error).strip() else ""
        raise CommandError(f"--dbc {dbc} is not a readable DBC file"
                           + (f": {text}" if text else "")) from None
    names = [m.name for m in database.messages]
    if args.message not in names:
        raise CommandError(f"--message {args.message!r} is not in the DBC {dbc}; it has "
                           f"{names}.")
    try:
        return CANExporter(args.dbc, args.message, args.signals, channel=args.channel,
                           interface=args.interface, log_file=args.log, **bus_kwargs)
    except OSError as error:
        if error.filename:  # the DBC or the log file
            raise
        raise CommandError(f"cannot open {bus}: {error.strerror or error}") from None
    except (can.CanError, NotImplementedError) as error:
        raise CommandError(f"cannot open {bus}: {error}") from None


def _stop_on_sigterm():
    # A service manager stops the stream with SIGTERM: end the loop like Ctrl-C,
    # so the summary is printed and the log file is flushed and closed.
    def interrupt(signum, frame):
        raise KeyboardInterrupt

    try:
        return signal.signal(signal.SIGTERM, interrupt)
    except ValueError:  # not in the main thread: leave signals alone
        return None


def read_samples(path, estimator=None):
    """Sensor samples from a ``.npy`` (2-D, no pickle) or ``.csv`` file.

    For a CSV, the columns are the estimator's ``feature_names_in_`` when it
    has them (in that order; other columns are ignored), otherwise every
    column, which must then number ``n_features_in_``.

    Parameters
    ----------
    path : str or path
    estimator : fitted estimator, default=None

    Returns
    -------
    samples : ndarray of shape (n_samples, n_features), float64
    """
    path = Path(path)
    if path.suffix.lower() not in (".npy", ".csv"):
        raise ValueError(f"--data must be a .npy or .csv file, got {path.name!r}.")
    if not path.is_file():
        raise FileNotFoundError(2, "No such file" if not path.exists() else "Not a file",
                                str(path))
    if path.suffix.lower() == ".npy":
        try:
            samples = np.load(path, allow_pickle=False)
        except ValueError as error:
            if "pickle" in str(error):
                raise ValueError(f"{path} holds Python objects (pickled), not a numeric "
                                 "array; --data refuses to unpickle.") from None
            raise ValueError(f"{path} is not a readable .npy array: {error}") from None
    else:
        import pandas as pd

        try:
            frame = pd.read_csv(path)
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as error:
            raise ValueError(f"{path} is not a readable CSV file: "
                             f"{str(error).strip().splitlines()[0]}") from None
        names = getattr(estimator, "feature_names_in_", None)
        if names is not None:
            missing = [n for n in names if n not in frame.columns]
            if missing:
                shown = ", ".join(map(str, missing[:5])) + (
                    f" and {len(missing) - 5} more" if len(missing) > 5 else "")
                raise ValueError(f"{path} lacks {len(missing)} of the model's "
                                 f"{len(names)} feature column(s): {shown}.")
            frame = frame[list(names)]
        try:
            samples = frame.to_numpy(dtype=np.float64)
        except ValueError:
            raise ValueError(f"{path} has non-numeric values in the model's feature "
                             "columns.") from None
    if not np.issubdtype(np.asarray(samples).dtype, np.number):
        raise ValueError(f"{path} does not hold numbers (dtype {samples.dtype}).")
    samples = np.asarray(samples, dtype=np.float64)
    n_features = getattr(estimator, "n_features_in_", samples.shape[-1])
    if samples.ndim != 2 or samples.shape[1] != n_features:
        raise ValueError(f"{path} holds samples of shape {samples.shape}; the model expects "
                         f"(n_samples, {n_features}).")
    return samples


def resolve_task(model, text):
    """The task label of ``model`` (estimator or predictor, its ``tasks_``) named ``text``.

    The command line only gives strings; labels such as ``0`` or ``1`` match by their
    text. An unknown name is returned as is, for the model to refuse with its message.
    """
    if text is None:
        return None
    tasks = list(getattr(model, "tasks_", []))
    if text in tasks:
        return text
    matches = [t for t in tasks if str(t) == text]
    return matches[0] if len(matches) == 1 else text


def _floats(text):
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number or comma-separated numbers, got {text!r}") from None
    return values[0] if len(values) == 1 else values


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _positive_float(text):
    return _number(text, zero=False)


def _non_negative_float(text):
    return _number(text, zero=True)


def _number(text, zero):
    """A finite positive number (or 0 with ``zero``), for argparse."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if zero and value == 0:
        return 0.0
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(
            f"must be {'0 or ' if zero else ''}a positive number, got {text}")
    return value


def _names(text):
    return [v.strip() for v in text.split(",") if v.strip()]
