"""Deployment benchmarks: single-step latency and a real-time loop on the virtual CAN bus.

1. Single-step latency (median, p99) of the raw module forward (a
   preallocated window tensor under ``torch.inference_mode``), of
   ``StreamingPredictor.step`` with the eager module, and with the traced
   (TorchScript, frozen) module. The three are measured interleaved in rounds
   so that load from other processes hits them alike.
2. ``run_stream`` at 200 Hz for 60 s: traced predictor -> SafetyLimiter ->
   CANExporter (python-can ``virtual`` bus, BLF log) with a CANReceiver on
   the same channel checking every frame.

The model is a default ``TaskIncrementalRegressor`` (TCN backbone, window 32)
on 12 sensor channels (two 6-axis IMUs) with one output (ankle angle),
trained for one epoch: latency depends on the architecture, not the fit.

Run from the repository root::

    python benchmarks/deploy/run.py            # both parts, ~75 s
    python benchmarks/deploy/run.py --loop-seconds 5

Results go to ``results.json`` (every number) and ``results.md`` (the tables) in ``--out``,
by default next to this script. Needs no data (the model is fitted on synthetic signals)
and the ``deploy`` extra (python-can).
"""

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import can
import numpy as np
import torch

from skprospective import TaskIncrementalRegressor
from skprospective._provenance import code_revision
from skprospective.deploy import (
    CANExporter,
    CANReceiver,
    SafetyLimiter,
    StreamingPredictor,
    run_stream,
)

HERE = Path(__file__).resolve().parent
N_FEATURES = 12
WINDOW = 32
RATE = 200.0


def fitted_model(seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(2000) / 100.0
    X = np.sin(2 * np.pi * t[:, None] * rng.uniform(0.5, 2, N_FEATURES)) \
        + 0.1 * rng.normal(size=(len(t), N_FEATURES))
    y = 10 * np.sin(2 * np.pi * 0.9 * t)
    tasks = np.repeat(["walk", "stairs"], len(t) // 2)
    est = TaskIncrementalRegressor(window=WINDOW, max_epochs=1, random_state=seed)
    return est.partial_fit(X, y, task=tasks), X


def summarize(seconds):
    us = np.asarray(seconds) * 1e6
    return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)),
            "mean_us": float(us.mean()), "n": int(us.size)}


def bench_latency(est, X, rounds=20, per_round=500, warmup=200):
    module = est.inference_module("walk")
    window = torch.as_tensor(X[:WINDOW], dtype=torch.float32).unsqueeze(0).contiguous()
    eager = StreamingPredictor(est, task="walk")
    traced = StreamingPredictor(est, task="walk", trace=True)

    def raw_forward(_):
        with torch.inference_mode():
            return module(window)

    variants = {"raw_forward": raw_forward, "eager_step": eager.step, "traced_step": traced.step}
    times = {name: [] for name in variants}
    clock = time.perf_counter
    for fn in variants.values():
        for i in range(warmup):
            fn(X[i])
    for r in range(rounds):
        for name, fn in variants.items():
            rows = X[r * per_round % len(X):][:per_round]
            for x in rows:
                t = clock()
                fn(x)
                times[name].append(clock() - t)
    return {name: summarize(t) for name, t in times.items()}


def bench_loop(est, X, seconds):
    n = int(round(seconds * RATE))
    samples = np.resize(X, (n, X.shape[1]))  # repeat the recording to fill the run
    channel = f"bench-{os.getpid()}"
    predictor = StreamingPredictor(est, task="walk", trace=True)
    limiter = SafetyLimiter(-20.0, 15.0, max_rate=300.0, rate_hz=RATE, watchdog_timeout=0.1)
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "bench.blf"
        with CANReceiver(channel=channel, signals=["AnkleAngle"]) as rx:
            with CANExporter(signals=["AnkleAngle"], channel=channel, log_file=log) as tx:
                report = run_stream(predictor, limiter, tx, samples, RATE)
            frames = rx.receive_all(timeout=0.5)
        logged = sum(1 for _ in can.LogReader(log))
    result = report.as_dict()
    result["receiver"] = rx.report()
    result["receiver"]["frames_out_of_limits"] = int(sum(
        not (-20.0 <= f.values[0] <= 15.0) for f in frames))
    result["frames_in_log"] = logged
    return result, str(report)


def machine():
    return {
        "python": platform.python_version(),
        "torch": torch.__version__,
        "python-can": can.__version__,
        "cpu": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "load_average_at_start": os.getloadavg(),
        "revision": code_revision(HERE),
    }


def markdown(results):
    lat = results["latency"]
    lines = [
        "# Deployment benchmarks",
        "",
        f"Written by `benchmarks/deploy/run.py` on {results['date']}"
        + (f" (code {results['machine']['revision']})" if "revision" in results["machine"]
           else "")
        + ". Model: default "
        f"`TaskIncrementalRegressor` (TCN), window {WINDOW}, {N_FEATURES} features, 1 output; "
        f"torch threads {results['machine']['torch_threads']}, "
        f"{results['machine']['cpu_count']} CPUs, load average at start "
        f"{', '.join(f'{v:.2f}' for v in results['machine']['load_average_at_start'])} "
        "(shared machine: read the p99 values with that in mind).",
        "",
        "## Single-step latency",
        "",
        "| variant | median (µs) | p99 (µs) | n |",
        "|---|---:|---:|---:|",
    ]
    for name, s in lat.items():
        lines.append(f"| {name} | {s['median_us']:.1f} | {s['p99_us']:.1f} | {s['n']} |")
    loop = results.get("loop")
    if loop:
        lines += [
            "",
            f"## Real-time loop: {loop['rate_hz']:g} Hz, {loop['duration_s']:.1f} s, "
            "virtual bus, BLF log, traced predictor",
            "",
            "| metric | value |",
            "|---|---:|",
            f"| ticks | {loop['ticks']} |",
            f"| frames sent | {loop['frames_sent']} |",
            f"| frames received / in log | {loop['receiver']['frames']} / "
            f"{loop['frames_in_log']} |",
            f"| counter gaps / checksum errors | {loop['receiver']['counter_gaps']} / "
            f"{loop['receiver']['checksum_errors']} |",
            f"| frames out of limits | {loop['receiver']['frames_out_of_limits']} |",
            f"| deadline misses (skipped ticks) | {loop['deadline_misses']} "
            f"({loop['skipped_ticks']}) |",
            f"| latency median / p99 / max (ms) | {loop['latency_median_ms']:.3f} / "
            f"{loop['latency_p99_ms']:.3f} / {loop['latency_max_ms']:.3f} |",
            f"| release lateness median / p99 / max (ms) | {loop['lateness_median_ms']:.3f} / "
            f"{loop['lateness_p99_ms']:.3f} / {loop['lateness_max_ms']:.3f} |",
            f"| jitter of frame intervals std / max (ms) | {loop['jitter_std_ms']:.3f} / "
            f"{loop['jitter_max_ms']:.3f} |",
            f"| limiter interventions | {loop['limiter']['interventions']} |",
            f"| bus errors / send timeouts | {loop['exporter']['bus_errors']} / "
            f"{loop['exporter']['send_timeouts']} |",
        ]
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loop-seconds", type=float, default=60.0,
                        help="length of the 200 Hz loop run (0 skips it)")
    parser.add_argument("--rounds", type=int, default=20, help="latency rounds (500 steps each)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--out", type=Path, default=HERE,
                        help="folder for results.json and results.md")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)

    est, X = fitted_model()
    results = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": machine()}
    results["latency"] = bench_latency(est, X, rounds=args.rounds)
    for name, s in results["latency"].items():
        print(f"{name:12s} median {s['median_us']:8.1f} us   p99 {s['p99_us']:8.1f} us")
    if args.loop_seconds > 0:
        results["loop"], text = bench_loop(est, X, args.loop_seconds)
        print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    (args.out / "results.md").write_text(markdown(results))
    print(f"wrote {args.out / 'results.json'} and {args.out / 'results.md'}")


if __name__ == "__main__":
    main()
