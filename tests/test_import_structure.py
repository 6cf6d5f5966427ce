"""The package's import structure, read from the source with ``ast`` (every import, also
those inside functions):

(a) no module imports a private name or a private module of *another* subpackage; the
    top-level ``_utils``, ``_compat`` and ``_provenance`` are the only private modules
    shared by all, and inside its own subpackage a module may import its private siblings;
(b) the module-level import graph has no cycle;
(c) the graph between the top-level subpackages is acyclic (one documented exemption);

and each public object has one import path, its subpackage.
"""

import ast
import importlib
import inspect
import warnings
from dataclasses import dataclass
from pathlib import Path

import pytest

import skprospective

PACKAGE_DIR = Path(skprospective.__file__).resolve().parent
SHARED_PRIVATE = {"_utils", "_compat", "_provenance"}
#: The top-level modules that make up the command line, one unit for (a) and (c).
CLI = {"cli"}

#: (importing module, enclosing function, imported module, names): edges that (c) skips.
EXEMPT = {
    # The deprecated alias skprospective.preprocessing.FGSM (removed in 0.3): the lazy import
    # inside the module __getattr__ runs only when someone asks for the old name, so it is
    # not an import-time dependency of preprocessing on evaluation (which needs
    # preprocessing). Delete this entry together with the alias.
    ("skprospective.preprocessing", "__getattr__", "skprospective.evaluation", ("FGSM",)),
}


@dataclass(frozen=True)
class Import:
    module: str  # the importing module
    path: str  # its file, relative to the package's parent
    line: int
    target: str  # the imported module
    name: str  # the imported attribute of ``target``, "" for a module import
    function: str  # the enclosing function, "" at module level
    source: str  # the statement, for messages

    def __str__(self):
        return f"{self.path}:{self.line}: {self.source}"


def module_files(package_dir):
    """Module name -> (file, is_package) for every module under ``package_dir``."""
    root = package_dir.parent
    modules = {}
    for path in sorted(package_dir.rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        modules[".".join(parts)] = (path, is_package)
    return modules


def _walk(node, function=""):
    """(node, enclosing function name) for every node below ``node``."""
    for child in ast.iter_child_nodes(node):
        yield child, function
        inner = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else (
            "<lambda>" if isinstance(child, ast.Lambda) else function)
        yield from _walk(child, inner)


def collect_imports(package_dir):
    """Every import of the package's own modules, in every module of ``package_dir``."""
    package = package_dir.name
    modules = module_files(package_dir)
    found = []
    for module, (path, is_package) in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        lines = path.read_text(encoding="utf-8").splitlines()
        rel = path.relative_to(package_dir.parent).as_posix()
        for node, function in _walk(tree):
            source = lines[node.lineno - 1].strip() if hasattr(node, "lineno") else ""
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name == package or alias.name.startswith(package + "."):
                        found.append(Import(module, rel, node.lineno, alias.name, "", function,
                                            source))
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = module.split(".") if is_package else module.split(".")[:-1]
                    base = base[: len(base) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if not (target == package or target.startswith(package + ".")):
                    continue
                for alias in node.names:
                    submodule = f"{target}.{alias.name}"
                    if submodule in modules:  # `from pkg import submodule`
                        found.append(Import(module, rel, node.lineno, submodule, "", function,
                                            source))
                    else:
                        found.append(Import(module, rel, node.lineno, target, alias.name,
                                            function, source))
    return found


def unit(module):
    """The top-level subpackage a module belongs to (the command line is one unit)."""
    parts = module.split(".")
    if len(parts) == 1:
        return parts[0]
    return "cli" if parts[1] in CLI else parts[1]


def is_private(module):
    return any(part.startswith("_") for part in module.split(".")[1:])


def private_imports_across_subpackages(imports):
    bad = []
    for imp in imports:
        if unit(imp.module) == unit(imp.target):
            continue
        shared = imp.target.split(".")[1:] in ([name] for name in SHARED_PRIVATE)
        dunder = imp.name.startswith("__") and imp.name.endswith("__")  # __version__
        if (is_private(imp.target) and not shared) or (imp.name.startswith("_")
                                                        and not dunder):
            bad.append(imp)
    return bad


def find_cycles(edges):
    """Every elementary cycle's nodes, one per strongly connected component (Tarjan)."""
    graph = {}
    for a, b in edges:
        graph.setdefault(a, set()).add(b)
        graph.setdefault(b, set())
    index, low, stack, on_stack, components = {}, {}, [], set(), []

    def connect(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or v in graph[v]:
                components.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return components


def describe_cycles(components, imports, key):
    """The imports along each cycle, file:line, for the failure message."""
    lines = []
    for component in components:
        members = set(component)
        lines.append(" <-> ".join(component))
        lines.extend(f"    {imp}" for imp in imports
                     if key(imp)[0] in members and key(imp)[1] in members
                     and key(imp)[0] != key(imp)[1])
    return "\n".join(lines)


def module_level_cycles(imports):
    edges = [(i.module, i.target) for i in imports if not i.function and i.module != i.target]
    return find_cycles(edges)


def subpackage_edges(imports):
    return [i for i in imports if unit(i.module) != unit(i.target)
            and (i.module, i.function, i.target, (i.name,)) not in EXEMPT]


IMPORTS = collect_imports(PACKAGE_DIR)


def test_the_walk_sees_the_package():
    modules = module_files(PACKAGE_DIR)
    assert {"skprospective", "skprospective.estimators._base", "skprospective.cli"} <= set(modules)
    assert len(IMPORTS) > 50
    nested = [i for i in IMPORTS if i.function]
    assert any(i.module == "skprospective.preprocessing" and i.function == "__getattr__"
               for i in nested)


def test_no_private_imports_across_subpackages():
    bad = private_imports_across_subpackages(IMPORTS)
    assert not bad, "private names or modules imported from another subpackage:\n" + "\n".join(
        f"  {imp}  ({unit(imp.module)} -> {imp.target}{'.' + imp.name if imp.name else ''})"
        for imp in bad)


def test_module_level_imports_have_no_cycle():
    cycles = module_level_cycles(IMPORTS)
    assert not cycles, "import cycles between modules:\n" + describe_cycles(
        cycles, [i for i in IMPORTS if not i.function], key=lambda i: (i.module, i.target))


def test_subpackages_depend_on_each_other_without_cycles():
    edges = subpackage_edges(IMPORTS)
    cycles = find_cycles([(unit(i.module), unit(i.target)) for i in edges])
    assert not cycles, "cycles between subpackages:\n" + describe_cycles(
        cycles, edges, key=lambda i: (unit(i.module), unit(i.target)))


def test_the_exemption_is_exactly_the_deprecated_fgsm_alias():
    exempt = [i for i in IMPORTS
              if (i.module, i.function, i.target, (i.name,)) in EXEMPT]
    assert len(exempt) == len(EXEMPT) == 1, "the FGSM alias is gone: remove its exemption"
    [imp] = exempt
    assert imp.path == "skprospective/preprocessing/__init__.py"
    # Without the exemption this edge would close a cycle through preprocessing and
    # evaluation (evaluation sits on top of everything that needs preprocessing).
    edges = subpackage_edges(IMPORTS) + exempt
    assert any({"evaluation", "preprocessing"} <= set(component) for component in find_cycles(
        [(unit(i.module), unit(i.target)) for i in edges]))


def _write(root, files):
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_the_checks_find_planted_violations(tmp_path):
    """The checker itself: a small package with one of each problem."""
    _write(tmp_path, {
        "pkg/__init__.py": "from .a import A\n",
        "pkg/_utils.py": "def helper():\n    pass\n",
        "pkg/a/__init__.py": "from ._x import A\n",
        "pkg/a/_x.py": ("from .._utils import helper\n"
                        "from ..b._y import B\n"  # (a): private module of b; a -> b
                        "A = 1\n"),
        "pkg/b/__init__.py": "from ._y import B\n",
        "pkg/b/_y.py": ("B = 2\n"
                        "def late():\n"
                        "    from ..a import _hidden\n"),  # (a): private name; b -> a (nested)
        "pkg/c/__init__.py": "from .one import C\n",
        "pkg/c/one.py": "from .two import D\nC = 3\n",  # (b): one <-> two at module level
        "pkg/c/two.py": "from .one import C\nD = 4\n",
    })
    imports = collect_imports(tmp_path / "pkg")
    bad = {(i.path, i.line) for i in private_imports_across_subpackages(imports)}
    assert bad == {("pkg/a/_x.py", 2), ("pkg/b/_y.py", 3)}
    assert module_level_cycles(imports) == [["pkg.c.one", "pkg.c.two"]]
    units = [(unit(i.module), unit(i.target)) for i in imports if unit(i.module) != unit(i.target)]
    assert ["a", "b"] in find_cycles(units)
    message = describe_cycles(module_level_cycles(imports), imports,
                              key=lambda i: (i.module, i.target))
    assert "pkg/c/one.py:1: from .two import D" in message


# ------------------------------------------------------------------- one import path

SUBPACKAGES = ["datasets", "deploy", "estimators", "evaluation", "metrics", "nn",
               "preprocessing", "rehearsal", "simulation", "strategies"]


def _exports(name):
    """The subpackage's ``__all__`` (a plain module without one: its public names)."""
    module = importlib.import_module(f"skprospective.{name}")
    names = getattr(module, "__all__", None)
    if names is None:
        names = [n for n in vars(module) if not n.startswith("_")
                 and getattr(getattr(module, n), "__module__", None) == module.__name__]
    return {export: getattr(module, export) for export in names}


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_public_objects_are_defined_in_their_subpackage(name):
    package = f"skprospective.{name}"
    for export, obj in _exports(name).items():
        if inspect.isclass(obj) or inspect.isfunction(obj):
            assert obj.__module__ == package or obj.__module__.startswith(package + "."), (
                f"{package}.{export} is defined in {obj.__module__}")


def test_no_public_object_is_exported_by_two_subpackages():
    owner = {}
    for name in SUBPACKAGES:
        for export, obj in _exports(name).items():
            if inspect.isclass(obj) or inspect.isfunction(obj):
                assert id(obj) not in owner, f"{export}: {owner.get(id(obj))} and {name}"
                owner[id(obj)] = name
    # The package root re-exports the estimators, and only them.
    for export in skprospective.__all__:
        if export != "__version__":
            assert getattr(skprospective, export) is getattr(skprospective.estimators, export)


def test_evaluation_no_longer_re_exports_the_simulation():
    import skprospective.evaluation as evaluation
    import skprospective.simulation as simulation

    for name in ("ClosedLoopResult", "KinematicCoupling", "LearnedCoupling", "closed_loop"):
        assert name in simulation.__all__
        assert not hasattr(evaluation, name)


def test_the_old_fgsm_path_warns_and_gives_the_evaluation_class():
    from skprospective.evaluation import FGSM

    line = inspect.currentframe().f_lineno + 2
    with pytest.warns(FutureWarning, match="moved to skprospective.evaluation.FGSM") as record:
        from skprospective.preprocessing import FGSM as OldFGSM
    assert OldFGSM is FGSM
    # Attributed to the importing line (``from`` may ask the module twice: both point here).
    assert record and {(Path(w.filename).name, w.lineno) for w in record} == {
        (Path(__file__).name, line)}
    assert "FGSM" not in importlib.import_module("skprospective.preprocessing").__all__
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        from skprospective.evaluation import FGSM as NewFGSM  # the new path is silent
    assert NewFGSM is FGSM
    with pytest.raises(AttributeError, match="no attribute 'Nope'"):
        getattr(importlib.import_module("skprospective.preprocessing"), "Nope")  # noqa: B009
