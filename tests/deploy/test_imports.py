"""Importing the package stays cheap: the heavy optional libraries load on first use."""

import json
import subprocess
import sys

import pytest

LAZY = ("can", "cantools", "matplotlib", "nolds", "onnxruntime", "onnx", "onnxscript",
        "skprospective.cli", "skprospective.deploy")
#: Statements run one after the other in one fresh interpreter (each loads at least what
#: the one before did, so one process checks them all), with what each may load.
STEPS = [
    ("import skprospective", set()),
    ("import skprospective.deploy", {"skprospective.deploy"}),
    ("from skprospective.deploy import StreamingPredictor, export_model, SafetyLimiter",
     {"skprospective.deploy"}),
    ("from skprospective.deploy import CANExporter", {"skprospective.deploy", "can", "cantools"}),
]


@pytest.fixture(scope="module")
def loaded():
    """Statement -> the optional modules loaded after it, from one fresh interpreter."""
    code = ["import json, sys", "out = {}"]
    for statement, _ in STEPS:
        code += [statement, f"out[{statement!r}] = [m for m in {LAZY!r} if m in sys.modules]"]
    code.append("print(json.dumps(out))")
    proc = subprocess.run([sys.executable, "-c", "\n".join(code)], capture_output=True,
                          text=True, timeout=300, check=True)
    return {k: set(v) for k, v in json.loads(proc.stdout.strip().splitlines()[-1]).items()}


def test_import_skprospective_loads_none_of_the_optional_libraries(loaded):
    assert loaded["import skprospective"] == set()


@pytest.mark.parametrize("statement, allowed", STEPS[1:])
def test_the_deploy_names_load_their_libraries_on_first_use(loaded, statement, allowed):
    assert loaded[statement] <= allowed
    if "CANExporter" in statement:  # the check can fail: the lazy names do load them
        assert {"can", "cantools"} <= loaded[statement]


def test_every_public_deploy_name_is_importable():
    import skprospective.deploy as deploy

    for name in deploy.__all__:
        assert getattr(deploy, name) is not None
    assert set(deploy.__all__) <= set(dir(deploy))
    with pytest.raises(AttributeError, match="no attribute 'Nope'"):
        deploy.Nope  # noqa: B018
