"""Deployment: stream a fitted model's predictions, safely, onto a CAN bus.

:func:`export_model` writes a device artifact (ONNX or ``torch.export``: the
inference graph and its metadata, no training state). The chain is
:class:`StreamingPredictor` (one sensor sample in, one joint angle out; an
estimator or an artifact) -> :class:`SafetyLimiter` (range, rate, NaN and
watchdog protection) -> :class:`CANExporter` (cantools encoding from a DBC,
python-can sending and logging), driven at a fixed rate by :func:`run_stream`.
:class:`CANReceiver` is the matching device side; :func:`file_kind` tells model
files and artifacts apart by their content. See ``docs/deployment.md``.

The names are imported on first use, so ``import skprospective.deploy`` loads
neither python-can, cantools nor onnxruntime until they are needed.
"""

import importlib

#: Public name -> the private module that defines it.
_LAZY = {
    "DEFAULT_DBC": "._codec",
    "DecodedCommand": "._codec",
    "JointCommandCodec": "._codec",
    "crc8_sae_j1850": "._codec",
    "CANExporter": "._exporter",
    "ExporterReport": "._exporter",
    "LimiterReport": "._limiter",
    "SafetyLimiter": "._limiter",
    "StreamReport": "._loop",
    "check_chain": "._loop",
    "run_stream": "._loop",
    "CANReceiver": "._receiver",
    "ReceivedCommand": "._receiver",
    "StreamingPredictor": "._streaming",
    "ModeSwitcher": "._modes",
    "decide_modes": "._modes",
    "export_model": "._artifact",
    "file_kind": "._artifact",
}

__all__ = [
    "DEFAULT_DBC",
    "CANExporter",
    "CANReceiver",
    "DecodedCommand",
    "ExporterReport",
    "JointCommandCodec",
    "LimiterReport",
    "ModeSwitcher",
    "ReceivedCommand",
    "SafetyLimiter",
    "StreamReport",
    "StreamingPredictor",
    "check_chain",
    "crc8_sae_j1850",
    "decide_modes",
    "export_model",
    "file_kind",
    "run_stream",
]


def __getattr__(name):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
