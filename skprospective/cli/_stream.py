"""The ``skprospective stream`` sub-command: replay a recording through the deployment chain."""

import argparse
import json
import signal
from pathlib import Path

import numpy as np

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
    io.add_argument("--model", required=True, help="model saved with skprospective.save_model")
    io.add_argument("--data", required=True,
                    help="sensor samples: .npy (2-D) or .csv with the model's feature columns")
    io.add_argument("--task", help="task (locomotion mode) head to use")
    io.add_argument("--trace", action="store_true", help="run the TorchScript-traced module")
    io.add_argument("--threads", type=int, default=1,
                    help="torch threads (default 1: lowest latency for one sample)")

    loop = p.add_argument_group("loop")
    loop.add_argument("--rate", type=float, default=200.0, help="loop rate in Hz (default 200)")
    loop.add_argument("--duration", type=float, help="seconds to run (default: whole file)")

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

    from ..deploy import CANExporter, SafetyLimiter, StreamingPredictor, run_stream
    from ..estimators import load_model

    torch.set_num_threads(args.threads)
    estimator = load_model(args.model)
    samples = read_samples(args.data, estimator)
    task = _resolve_task(estimator, args.task)
    predictor = StreamingPredictor(estimator, task=task, trace=args.trace)
    limiter = SafetyLimiter(
        args.lower, args.upper, args.max_rate, args.rate, neutral=args.neutral,
        initial=args.initial, watchdog_timeout=args.watchdog or None,
        on_timeout=args.on_timeout,
    )
    bus_kwargs = {} if args.bitrate is None else {"bitrate": args.bitrate}
    previous = _stop_on_sigterm()
    try:
        with CANExporter(args.dbc, args.message, args.signals, channel=args.channel,
                         interface=args.interface, log_file=args.log, **bus_kwargs) as exporter:
            report = run_stream(predictor, limiter, exporter, samples, args.rate,
                                duration=args.duration)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    print(report)
    if args.json:
        Path(args.json).write_text(json.dumps(report.as_dict(), indent=2) + "\n")
    return 130 if report.interrupted else 0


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
    if path.suffix.lower() == ".npy":
        samples = np.load(path, allow_pickle=False)
    elif path.suffix.lower() == ".csv":
        import pandas as pd

        frame = pd.read_csv(path)
        names = getattr(estimator, "feature_names_in_", None)
        if names is not None:
            missing = [n for n in names if n not in frame.columns]
            if missing:
                raise ValueError(f"{path} lacks the model's feature column(s) {missing}.")
            frame = frame[list(names)]
        samples = frame.to_numpy(dtype=np.float64)
    else:
        raise ValueError(f"--data must be a .npy or .csv file, got {path.name!r}.")
    samples = np.asarray(samples, dtype=np.float64)
    n_features = getattr(estimator, "n_features_in_", samples.shape[-1])
    if samples.ndim != 2 or samples.shape[1] != n_features:
        raise ValueError(f"{path} holds samples of shape {samples.shape}; the model expects "
                         f"(n_samples, {n_features}).")
    return samples


def _resolve_task(estimator, text):
    # The command line only gives strings; match labels such as 0 or 1 by their text.
    if text is None:
        return None
    tasks = list(getattr(estimator, "tasks_", []))
    if text in tasks:
        return text
    matches = [t for t in tasks if str(t) == text]
    return matches[0] if len(matches) == 1 else text


def _floats(text):
    values = [float(v) for v in text.split(",")]
    return values[0] if len(values) == 1 else values


def _names(text):
    return [v.strip() for v in text.split(",") if v.strip()]
