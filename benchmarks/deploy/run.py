"""Deployment benchmarks: artifact size, streaming-step latency per runtime, import time,
and a real-time loop on the virtual CAN bus.

Model: the default ``TaskIncrementalRegressor`` (TCN backbone, window 32, fine-tuning) on
the bundled OpenCap activities, the seven tasks of ``skprospective demo`` in order (81
residual-body inputs -> right knee angle), one epoch per task: size and latency depend on
the architecture, not on the fit. Everything below comes from one run of this script.

1. **Artifact size**: ``export_model`` with the seven task heads, ONNX and ``.pt2``.
2. **Single-step latency** (one window, batch 1, one thread), all variants interleaved in
   rounds (the order reversed every other round) so that load from other processes hits
   them alike: the raw eager module forward (``inference_mode``, a preallocated window),
   ``StreamingPredictor.step`` eager, traced (TorchScript: the deprecated ``trace=True``,
   today's fastest), on the ONNX artifact (onnxruntime) and on the ``.pt2`` artifact
   (``torch.export``), and the raw onnxruntime call the ONNX step wraps.
3. **Import time**: ``import skprospective`` against ``import torch, sklearn``, each in a
   fresh interpreter, alternated, medians.
4. **Real-time loop**: ``run_stream`` at 200 Hz for 60 s per predictor (the artifact
   on onnxruntime, then today's traced predictor; ``--loops`` adds eager or
   torch.export): ``SafetyLimiter`` -> ``CANExporter`` (python-can ``virtual`` bus, BLF
   log) with a ``CANReceiver`` on the channel decoding every frame; the task of each tick
   is the recording's own, so the head switches as it would.
5. **save_model size**: the README quick-start model (``ProspectiveRehearsalRegressor``,
   window 32, three tasks), saved in the current format and in format 1's layout (every
   rehearsal window stored whole), for comparison. It is trained for
   ``--quickstart-epochs`` (default 2, not the README's 30, to keep the run short): the
   size depends little on it (the weights have a fixed size and the reservoir keeps
   the same windows; only the number of rehearsal samples may change: 6.51 MB after 1
   epoch and 6.74 MB after 3 when this was written).

The machine's load (1-minute load average and the share of both cores busy, from
``/proc/stat``) is recorded for every part: latency numbers mean little under load.

Run from the repository root::

    python benchmarks/deploy/run.py                  # 4-6 minutes (2 x 60 s loops)
    python benchmarks/deploy/run.py --loop-seconds 5 --no-quickstart    # about 2 minutes

The committed ``results.md`` was written with ``--rounds 20 --imports 5`` (the defaults
then) and took 8.0 minutes on the 2 shared cores at a load average of 5 to 6; the
defaults are now 10 rounds and 3 interpreters (about 2.5 minutes less at that load).

Results go to ``results.json`` (every number) and ``results.md`` (the tables) in ``--out``,
by default next to this script. Needs the ``deploy`` extra (onnx, onnxscript, onnxruntime).
"""

import argparse
import io
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
WINDOW = 32
RATE = 200.0
TASK_ORDER = ["walking", "walking_toe_in", "walking_toe_out", "walking_trunk_sway",
              "sit_to_stand", "squat", "drop_jump"]
LOWER, UPPER, MAX_RATE = -10.0, 140.0, 600.0  # knee limits (deg, deg/s) for the loop


# ------------------------------------------------------------------------ machine load

class Load:
    """The machine's load over a part of the run: load average and busy CPU share."""

    def __init__(self):
        self.start = os.getloadavg()[0]
        self._cpu = _cpu_times()
        self._t = time.perf_counter()

    def stop(self):
        busy, total = (b - a for a, b in zip(self._cpu, _cpu_times()))
        return {"loadavg_1min_start": round(self.start, 2),
                "loadavg_1min_end": round(os.getloadavg()[0], 2),
                "cpu_busy_percent": round(100 * busy / total, 1) if total else None,
                "seconds": round(time.perf_counter() - self._t, 1)}


def _cpu_times():
    try:
        fields = [int(v) for v in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    except OSError:
        return (0, 0)
    idle = fields[3] + fields[4]  # idle + iowait
    return (sum(fields) - idle, sum(fields))


# ------------------------------------------------------------------------------ model

def opencap():
    from skprospective.datasets import load_opencap_activities, residual_limb

    bunch = residual_limb(load_opencap_activities(target="knee_angle_r"),
                          target="knee_angle_r", level="transfemoral")
    return (bunch.data, np.asarray(bunch.target, dtype=float).ravel(),
            np.asarray(bunch.task), np.asarray(bunch.sequence), bunch.sampling_rate)


def fitted_model(data, seed=0):
    from skprospective import TaskIncrementalRegressor

    X, y, task, sequence, _ = data
    est = TaskIncrementalRegressor(window=WINDOW, max_epochs=1, random_state=seed)
    for label in TASK_ORDER:
        rows = task == label
        est.partial_fit(X[rows], y[rows], task=label, sequence=sequence[rows])
    return est


def artifacts(est, data, folder):
    from skprospective.deploy import export_model

    out = {}
    for fmt in ("onnx", "pt2"):
        path = Path(folder) / f"knee_7tasks.{fmt}"
        start = time.perf_counter()
        meta = export_model(est, path, format=fmt, sampling_rate=data[4],
                            output_names=["knee_angle_r"], units="deg")
        out[fmt] = {"path": str(path), "bytes": path.stat().st_size,
                    "export_seconds": round(time.perf_counter() - start, 1),
                    "tasks": meta["tasks"], "content_sha256": meta["content_sha256"]}
    return out


# ---------------------------------------------------------------------------- latency

def summarize(seconds):
    us = np.asarray(seconds) * 1e6
    return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)),
            "p90_us": float(np.percentile(us, 90)), "min_us": float(us.min()),
            "mean_us": float(us.mean()), "n": int(us.size)}


def bench_latency(est, X, arts, rounds=20, per_round=500, warmup=200):
    import warnings

    import torch

    from skprospective.deploy import StreamingPredictor

    task = "walking"
    module = est.inference_module(task)
    window = torch.as_tensor(X[:WINDOW], dtype=torch.float32).unsqueeze(0).contiguous()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        traced = StreamingPredictor(est, task=task, trace=True)
    eager = StreamingPredictor(est, task=task)
    onnx_step = StreamingPredictor.from_artifact(arts["onnx"]["path"], task=task)
    pt2_step = StreamingPredictor.from_artifact(arts["pt2"]["path"], task=task)
    session = onnx_step._runner.session
    binding = onnx_step._runner.bindings[0]

    def raw_forward(_):
        with torch.inference_mode():
            return module(window)

    def raw_onnxruntime(_):
        session.run_with_iobinding(binding)

    variants = {
        "raw module forward (eager, inference_mode)": raw_forward,
        "step, eager estimator": eager.step,
        "step, traced (TorchScript, deprecated)": traced.step,
        "step, ONNX artifact (onnxruntime)": onnx_step.step,
        "step, .pt2 artifact (torch.export)": pt2_step.step,
        "raw onnxruntime run (IO binding)": raw_onnxruntime,
    }
    # Same values before timing anything.
    check = {name: [] for name in variants if name.startswith("step")}
    for x in X[:64]:
        for name in check:
            check[name].append(variants[name](x))
    ref = np.asarray(check["step, eager estimator"])
    parity = {name: float(np.max(np.abs(np.asarray(v) - ref))) for name, v in check.items()}
    times = {name: [] for name in variants}
    clock = time.perf_counter
    for fn in variants.values():
        for i in range(warmup):
            fn(X[i])
    for r in range(rounds):
        order = list(variants.items())
        if r % 2:
            order.reverse()
        rows = X[r * per_round % len(X):][:per_round]
        for name, fn in order:
            for x in rows:
                t = clock()
                fn(x)
                times[name].append(clock() - t)
    return {name: summarize(t) for name, t in times.items()}, parity


# ------------------------------------------------------------------------ import time

def bench_imports(repeats=7):
    """``import torch, sklearn``, then ``import skprospective`` on top of it, timed in each
    of ``repeats`` fresh interpreters (wall and CPU time), and the ``-X importtime`` self
    cost of the modules ``import skprospective`` loads beyond ``import torch, sklearn``.

    Bytecode is cached (in a temporary ``PYTHONPYCACHEPREFIX``), as for an installed
    package; environments with ``PYTHONDONTWRITEBYTECODE=1`` (this machine's) recompile
    the package's sources at every import instead.
    """
    code = ("import time\n"
            "t, c = time.perf_counter(), time.process_time()\n"
            "import torch, sklearn\n"
            "t1, c1 = time.perf_counter(), time.process_time()\n"
            "import skprospective\n"
            "t2, c2 = time.perf_counter(), time.process_time()\n"
            "print(t1 - t, c1 - c, t2 - t1, c2 - c1)")
    with tempfile.TemporaryDirectory() as cache:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env["PYTHONPYCACHEPREFIX"] = cache

        def python(*args):
            return subprocess.run([sys.executable, *args], capture_output=True, text=True,
                                  check=True, env=env)

        python("-c", "import skprospective")  # compile and cache every module once
        runs = [[float(v) for v in python("-c", code).stdout.split()] for _ in range(repeats)]
        extra = []
        for _ in range(2):
            base = _self_times(python("-X", "importtime", "-c", "import torch, sklearn").stderr)
            ours = _self_times(python("-X", "importtime", "-c", "import skprospective").stderr)
            extra.append({k: v for k, v in ours.items() if k not in base})
        probe = ("import sys, skprospective; print(','.join(m for m in ('can', 'cantools', "
                 "'matplotlib', 'nolds', 'onnxruntime', 'skprospective.cli', "
                 "'skprospective.deploy') if m in sys.modules))")
        loaded = python("-c", probe).stdout.strip()
    runs = np.asarray(runs)
    result = {
        "import torch, sklearn": {"wall_median_s": float(np.median(runs[:, 0])),
                                  "cpu_median_s": float(np.median(runs[:, 1]))},
        "then import skprospective": {"wall_median_s": float(np.median(runs[:, 2])),
                                      "cpu_median_s": float(np.median(runs[:, 3]))},
        "runs": runs.tolist(),
    }
    groups = {}
    for e in extra:
        for module, us in e.items():
            top = "skprospective" if module.startswith("skprospective") else module.split(".")[0]
            groups.setdefault(top, []).append(us)
    result["extra_modules"] = {
        "self_s_median": statistics.median(sum(e.values()) for e in extra) / 1e6,
        "n_modules": statistics.median(len(e) for e in extra),
        "self_s_by_package": {k: round(sum(v) / len(extra) / 1e6, 4) for k, v in
                              sorted(groups.items(), key=lambda kv: -sum(kv[1]))[:6]},
    }
    result["optional_modules_loaded"] = [m for m in loaded.split(",") if m]
    return result


def _self_times(importtime):
    out = {}
    for line in importtime.splitlines():
        parts = line.split("|")
        if len(parts) == 3 and parts[0].startswith("import time:"):
            try:
                out[parts[2].strip()] = int(parts[0].split(":")[1])
            except ValueError:  # the header line
                continue
    return out


# ------------------------------------------------------------------------------- loop

def bench_loop(predictor, samples, tasks, seconds):
    import can

    from skprospective.deploy import CANExporter, CANReceiver, SafetyLimiter, run_stream

    n = int(round(seconds * RATE))
    samples = np.resize(samples, (n, samples.shape[1]))  # repeat the recording to fill
    tasks = np.resize(tasks, n)
    channel = f"bench-{os.getpid()}-{predictor.runtime}"
    limiter = SafetyLimiter(LOWER, UPPER, max_rate=MAX_RATE, rate_hz=RATE,
                            watchdog_timeout=0.1)
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "bench.blf"
        with CANReceiver(channel=channel, signals=["KneeAngle"]) as rx:
            with CANExporter(signals=["KneeAngle"], channel=channel, log_file=log) as tx:
                report = run_stream(predictor, limiter, tx, samples, RATE, tasks=tasks)
            frames = rx.receive_all(timeout=0.5)
        logged = sum(1 for _ in can.LogReader(log))
    result = report.as_dict()
    result["receiver"] = rx.report()
    result["receiver"]["frames_out_of_limits"] = int(sum(
        not (LOWER <= f.values[0] <= UPPER) for f in frames))
    result["frames_in_log"] = logged
    return result


def loop_predictors(est, arts, which):
    import warnings

    from skprospective.deploy import StreamingPredictor

    first = TASK_ORDER[0]
    for name in which:
        if name == "onnxruntime":
            yield name, StreamingPredictor.from_artifact(arts["onnx"]["path"], task=first)
        elif name == "torch.export":
            yield name, StreamingPredictor.from_artifact(arts["pt2"]["path"], task=first)
        elif name == "traced":
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)
                yield name, StreamingPredictor(est, task=first, trace=True)
        else:
            yield name, StreamingPredictor(est, task=first)


# ------------------------------------------------------------------ save_model size

def bench_quickstart(data, epochs=2):
    """The README quick-start model: file size now and in format 1's layout."""
    import torch

    from skprospective import ProspectiveRehearsalRegressor, save_model

    X, y, task, sequence, _ = data
    model = ProspectiveRehearsalRegressor(window=32, random_state=0, max_epochs=epochs,
                                          dynamics_epochs=epochs)
    start = time.perf_counter()
    for label in ["walking", "sit_to_stand", "squat"]:
        rows = task == label
        model.partial_fit(X[rows], y[rows], task=label, sequence=sequence[rows])
    fit_seconds = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "knee.pt"
        save_model(model, path)
        now = path.stat().st_size
        archive = torch.load(path, weights_only=True)
    # Format 1 stored every kept step's window (and every rehearsal window) whole: the
    # same archive with those arrays expanded back, written to memory for its size.
    state = archive["state"]
    buffer = state["buffer"]
    items = buffer.pop("items")
    buffer.pop("layout")
    buffer["items"] = [[i["samples"][i["windows"].long()], i["targets"], i["keys"]]
                       for i in items]
    buffer["extras"] = [{k: (i["samples"][i[k].long()] if k == "future" else i[k])
                         for k in ("future", "paths", "n_future", "positions") if k in i}
                        for i in items]
    state["rehearsal"]["samples"] = [
        [p["rows"][p["index"].long()] if isinstance(p, dict) else p for p in parts]
        for parts in state["rehearsal"]["samples"]]
    archive["version"] = 1
    blob = io.BytesIO()
    torch.save(archive, blob)
    return {"bytes_now": now, "bytes_format_1_layout": blob.getbuffer().nbytes,
            "fit_seconds": round(fit_seconds, 1), "epochs": epochs,
            "n_weights": sum(p.numel() for p in model.module_.parameters())}


# --------------------------------------------------------------------------- report

def machine():
    import can
    import onnx
    import onnxruntime
    import onnxscript
    import torch

    from skprospective._provenance import code_revision

    return {
        "python": platform.python_version(),
        "torch": torch.__version__,
        "onnx": onnx.__version__,
        "onnxscript": onnxscript.__version__,
        "onnxruntime": onnxruntime.__version__,
        "python-can": can.__version__,
        "cpu": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "load_average_at_start": os.getloadavg(),
        "uptime_at_start": _uptime(),
        "revision": code_revision(HERE),
    }


def _uptime():
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return None


def _load(d):
    return (f"load average {d['loadavg_1min_start']:.2f} -> {d['loadavg_1min_end']:.2f}, "
            f"CPUs {d['cpu_busy_percent']:.0f} % busy over {d['seconds']:.0f} s")


def markdown(results):
    m = results["machine"]
    lines = [
        "# Deployment benchmarks",
        "",
        f"Written by `benchmarks/deploy/run.py` on {results['date']} (code {m['revision']}): "
        f"one run. Model: default `TaskIncrementalRegressor` (TCN), window {WINDOW}, "
        f"{results['model']['n_features']} features (bundled OpenCap, transfemoral knee), "
        f"{len(TASK_ORDER)} task heads, 1 output; torch {m['torch']}, onnxruntime "
        f"{m['onnxruntime']}, {m['torch_threads']} thread, {m['cpu_count']} CPUs shared with "
        "other jobs. The load of each part is given beside it: times under load are longer "
        "and their tails much longer than on an idle core.",
        "",
        f"Machine at the start: `{m.get('uptime_at_start')}`; at the end: "
        f"`{results['load'].get('uptime_at_end')}`. The whole run took "
        f"{results.get('seconds', 0) / 60:.1f} min.",
        "",
        "## Artifact size (7 task heads)",
        "",
        "| format | bytes | KB | export (s) |",
        "|---|---:|---:|---:|",
    ]
    for fmt, a in results["artifacts"].items():
        lines.append(f"| {fmt} | {a['bytes']} | {a['bytes'] / 1024:.0f} | "
                     f"{a['export_seconds']} |")
    lat, load = results["latency"], results["load"]["latency"]
    traced = lat["step, traced (TorchScript, deprecated)"]["median_us"]
    lines += [
        "",
        f"## Single step: one window, batch 1, one thread ({_load(load)})",
        "",
        "| variant | median (µs) | p90 (µs) | p99 (µs) | min (µs) | vs traced step | n |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, s in lat.items():
        lines.append(f"| {name} | {s['median_us']:.1f} | {s['p90_us']:.1f} | "
                     f"{s['p99_us']:.1f} | {s['min_us']:.1f} | "
                     f"{s['median_us'] / traced:.2f}x | {s['n']} |")
    parity = results["parity_vs_eager_step_deg"]
    lines += ["", "Largest difference from the eager step over the first 64 samples (deg): "
              + ", ".join(f"{k.removeprefix('step, ')} {v:.1e}" for k, v in parity.items()
                          if v or "eager" not in k) + "."]
    imp = results["imports"]
    lines += [
        "",
        f"## Import time ({_load(results['load']['imports'])})",
        "",
        "| in one fresh interpreter | wall median (s) | CPU median (s) |",
        "|---|---:|---:|",
        *(f"| `{k}` | {v['wall_median_s']:.3f} | {v['cpu_median_s']:.3f} |"
          for k, v in imp.items() if isinstance(v, dict) and "wall_median_s" in v),
        "",
        f"Medians of {len(imp['runs'])} fresh interpreters, bytecode cached. The "
        f"{imp['extra_modules']['n_modules']:.0f} modules `import skprospective` loads beyond "
        f"`import torch, sklearn` cost {imp['extra_modules']['self_s_median']:.3f} s "
        "(`-X importtime` self times: "
        + ", ".join(f"{k} {v:.3f} s" for k, v in imp["extra_modules"]["self_s_by_package"].items())
        + "). Optional libraries it loads: "
        f"{', '.join(imp['optional_modules_loaded']) or 'none'}. Target: at most 0.2 s "
        f"beyond `import torch, sklearn`; measured "
        f"{imp['then import skprospective']['wall_median_s']:.3f} s wall "
        f"({imp['then import skprospective']['cpu_median_s']:.3f} s CPU).",
    ]
    loops = results.get("loops")
    if loops:
        lines += [
            "",
            f"## Real-time loop: {RATE:g} Hz, virtual bus, BLF log, receiver decoding every "
            "frame",
            "",
            "| metric | " + " | ".join(loops) + " |",
            "|---|" + "---:|" * len(loops),
        ]
        rows = [
            ("machine load", lambda r: f"{r['load']['loadavg_1min_start']:.2f}, "
                                       f"{r['load']['cpu_busy_percent']:.0f} % busy"),
            ("ticks / frames sent", lambda r: f"{r['ticks']} / {r['frames_sent']}"),
            ("frames received / in log", lambda r: f"{r['receiver']['frames']} / "
                                                   f"{r['frames_in_log']}"),
            ("counter gaps / checksum errors", lambda r: f"{r['receiver']['counter_gaps']} / "
                                                         f"{r['receiver']['checksum_errors']}"),
            ("frames out of limits", lambda r: str(r["receiver"]["frames_out_of_limits"])),
            ("deadline misses (skipped ticks)",
             lambda r: f"{r['deadline_misses']} ({r['skipped_ticks']})"),
            ("latency median / p99 / max (ms)",
             lambda r: f"{r['latency_median_ms']:.3f} / {r['latency_p99_ms']:.3f} / "
                       f"{r['latency_max_ms']:.3f}"),
            ("jitter of frame intervals std / max (ms)",
             lambda r: f"{r['jitter_std_ms']:.3f} / {r['jitter_max_ms']:.3f}"),
            ("limiter interventions", lambda r: str(r["limiter"]["interventions"])),
            ("bus errors / send timeouts",
             lambda r: f"{r['exporter']['bus_errors']} / {r['exporter']['send_timeouts']}"),
        ]
        for label, fn in rows:
            lines.append(f"| {label} | " + " | ".join(fn(r) for r in loops.values()) + " |")
    quick = results.get("quickstart")
    if quick:
        lines += [
            "",
            "## save_model size: the README quick-start model",
            "",
            "| layout | bytes | MB |",
            "|---|---:|---:|",
            f"| format 1 (every rehearsal window whole) | {quick['bytes_format_1_layout']} | "
            f"{quick['bytes_format_1_layout'] / 1e6:.1f} |",
            f"| current (distinct rows + indices) | {quick['bytes_now']} | "
            f"{quick['bytes_now'] / 1e6:.1f} |",
            "",
            f"Trained {quick['epochs']} epoch(s) per task (the README's model trains 30; the "
            f"size depends little on it, see the script's docstring); {quick['n_weights']} "
            f"network weights ({4 * quick['n_weights'] / 1e6:.2f} MB as float32). Format 1's "
            "layout is this run's archive with the compact arrays expanded back, as format 1 "
            "wrote them.",
        ]
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loop-seconds", type=float, default=60.0,
                        help="length of each 200 Hz loop run (0 skips them)")
    parser.add_argument("--loops", default="onnxruntime,traced",
                        help="comma-separated predictors for the loop (onnxruntime, "
                        "torch.export, traced, eager)")
    parser.add_argument("--rounds", type=int, default=10, help="latency rounds (500 steps each)")
    parser.add_argument("--imports", type=int, default=3,
                        help="fresh interpreters per import statement")
    parser.add_argument("--no-quickstart", dest="quickstart", action="store_false",
                        help="skip training the README quick-start model for its "
                        "save_model size")
    parser.add_argument("--quickstart-epochs", type=int, default=2,
                        help="epochs of the quick-start model (the size does not depend "
                        "on them; default 2)")
    parser.add_argument("--out", type=Path, default=HERE,
                        help="folder for results.json and results.md")
    args = parser.parse_args(argv)

    import torch

    torch.set_num_threads(1)
    started = time.perf_counter()
    results = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": machine(), "load": {},
               "arguments": {k: str(v) for k, v in vars(args).items()}}
    data = opencap()
    X = np.array(data[0], dtype=np.float64)  # a writable copy
    est = fitted_model(data)
    results["model"] = {"n_features": X.shape[1], "tasks": TASK_ORDER, "window": WINDOW}
    with tempfile.TemporaryDirectory() as folder:
        arts = artifacts(est, data, folder)
        for fmt, a in arts.items():
            print(f"artifact {fmt}: {a['bytes'] / 1024:.0f} KB")
        load = Load()
        results["latency"], results["parity_vs_eager_step_deg"] = bench_latency(
            est, X, arts, rounds=args.rounds)
        results["load"]["latency"] = load.stop()
        for name, s in results["latency"].items():
            print(f"{name:45s} median {s['median_us']:8.1f} us   p99 {s['p99_us']:8.1f} us")
        load = Load()
        results["imports"] = bench_imports(args.imports)
        results["load"]["imports"] = load.stop()
        print({k: v for k, v in results["imports"].items() if k != "runs"})
        if args.loop_seconds > 0:
            results["loops"] = {}
            for name, predictor in loop_predictors(est, arts, args.loops.split(",")):
                load = Load()
                loop = bench_loop(predictor, X, data[2], args.loop_seconds)
                loop["load"] = load.stop()
                results["loops"][name] = loop
                print(f"loop {name}: {loop['deadline_misses']} deadline misses, "
                      f"{loop['receiver']['counter_gaps']} counter gaps, "
                      f"{loop['receiver']['frames_out_of_limits']} out of limits")
        for a in arts.values():
            del a["path"]
        results["artifacts"] = arts
    if args.quickstart:
        load = Load()
        results["quickstart"] = bench_quickstart(data, args.quickstart_epochs)
        results["load"]["quickstart"] = load.stop()
        print(results["quickstart"])
    results["load"]["end_loadavg"] = os.getloadavg()
    results["load"]["uptime_at_end"] = _uptime()
    results["seconds"] = round(time.perf_counter() - started, 1)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    (args.out / "results.md").write_text(markdown(results))
    print(f"wrote {args.out / 'results.json'} and {args.out / 'results.md'}")


if __name__ == "__main__":
    main()
