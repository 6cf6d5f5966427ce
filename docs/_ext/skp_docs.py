"""The documentation's own Sphinx extension: exact docstring exemptions, data, links.

1. ``skp_known_violations`` (``{object name: {check code, ...}}``, set in ``conf.py``)
   lists docstring violations that are known and waiting for their owners. numpydoc's
   own validation skips exactly those objects (``numpydoc_validation_exclude`` is built
   from their escaped, anchored names); this extension validates them itself with the
   same checks and warns, so ``-W`` fails, on any violation that is *not* listed and on
   a listed one that is gone (the entry must then be deleted). Nothing else is exempt.
2. Public data objects (``BACKBONES``, ``STRATEGIES``, ...) have no docstring of their
   own (``inspect.getdoc`` would give the docstring of ``dict`` or of the scorer's
   class), so numpydoc's validation is switched off while one is documented. Instead
   each must have a ``#:`` doc comment where it is assigned (found in whichever module
   of the package defines it): without one the build warns ``SS01``. The value is shown
   short (a path relative to the package, the keys of a dict).
3. Strategy subclasses are documented with their own methods only: the hooks a
   subclass overrides (``penalty``, ``end_task``, ...) are documented once, on
   :class:`skprospective.strategies.Strategy`.
4. numpydoc writes parameter types into reST as they are, where a fitted attribute in
   a shape, ``(n_features_in_,)``, reads as a hyperlink reference: trailing underscores
   of names in type descriptions are escaped.
5. Offline (``skp_offline``), ``:ref:`` and ``:term:`` roles in docstrings inherited
   from scikit-learn (``set_fit_request``, ``get_metadata_routing``) point into
   scikit-learn's inventory, which is not there: they become plain text.
6. The Markdown pages (and the ``benchmarks/`` files ``benchmarks.md`` includes) are
   written for reading in the repository too: their relative links may point at
   folders and files outside ``docs/``, which the site does not serve. A link to an
   included benchmark becomes a link to its section of the benchmarks page, a link to
   any other existing file of the repository becomes inline code, and a link to a
   missing file is left alone, so MyST reports it. Images are included with
   ``:relative-images:``.
"""

import importlib
import inspect
import pkgutil
import re
from pathlib import Path

from numpydoc.docscrape_sphinx import get_doc_object
from numpydoc.validate import validate
from sphinx.pycode import ModuleAnalyzer
from sphinx.util import logging

logger = logging.getLogger(__name__)

_LINK = re.compile(r"(?<!!)\[(?P<text>[^\]]*)\]\((?P<target>[^)\s]+)\)")


def benchmark_label(folder):
    """The label of a benchmark folder's section on the benchmarks page."""
    return "bench-" + folder.replace("_", "-")


def _is_data(what, obj):
    return what == "data" and not inspect.isclass(obj) and not inspect.isroutine(obj)


def _doc_comment(name, obj):
    """The ``#:`` comment of the assignment that defines public data ``name``."""
    package, _, attr = name.rpartition(".")
    candidates = [package]
    module = importlib.import_module(package)
    if hasattr(module, "__path__"):
        # Never a ``__main__`` module: importing it runs the command line.
        candidates += [info.name for info in pkgutil.walk_packages(module.__path__,
                                                                   prefix=package + ".")
                       if not info.name.endswith("__main__")]
    for modname in candidates:
        try:
            defined = importlib.import_module(modname)
            docs = ModuleAnalyzer.for_module(modname).find_attr_docs()
        except Exception:  # noqa: BLE001 (a module that cannot be analysed has none)
            continue
        if getattr(defined, attr, None) is obj and ("", attr) in docs:
            return [line for line in docs["", attr] if line is not None]
    return []


def _short_value(obj):
    if isinstance(obj, Path):
        parts = obj.parts
        if "skprospective" in parts:
            return "``" + "/".join(parts[len(parts) - parts[::-1].index("skprospective") - 1:]) \
                + "`` (inside the installed package)"
        return f"``{obj.name}``"
    if isinstance(obj, dict):
        return "a dict with the keys " + ", ".join(f"``{key!r}``" for key in obj)
    text = repr(obj)
    return f"``{text}``" if len(text) <= 200 else None


def _document_data(app, what, name, obj, options, lines):
    if not _is_data(what, obj):
        return
    # numpydoc would validate the docstring of the value's type: off for this object.
    app.env.skp_checks = app.config.numpydoc_validation_checks
    app.config.numpydoc_validation_checks = set()
    comment = _doc_comment(name, obj)
    lines[:] = list(comment)
    value = _short_value(obj)
    if value:
        lines += ["", f"Value: {value}."]
    known = app.config.skp_known_violations
    if name in known:
        app.env.skp_seen_violations = getattr(app.env, "skp_seen_violations", set()) | {name}
    expected = set(known.get(name, ()))
    if not comment and "SS01" not in expected:
        logger.warning("[skp_docs] %s: SS01: public data without a #: doc comment where it "
                       "is assigned", name)
    if comment and "SS01" in expected:
        logger.warning("[skp_docs] %s no longer has SS01: delete it from "
                       "skp_known_violations in docs/conf.py", name)


def _restore_checks(app, what, name, obj, options, lines):
    checks = getattr(app.env, "skp_checks", None)
    if checks is not None:
        app.config.numpydoc_validation_checks = checks
        app.env.skp_checks = None


def _offline_sklearn_roles(app, what, name, obj, options, lines):
    if not app.config.skp_offline:
        return
    module = getattr(obj, "__module__", "") or ""
    qualname = getattr(obj, "__qualname__", "") or ""
    if module.startswith("skprospective") and "RequestMethod" not in qualname:
        return
    role = re.compile(r":(?:ref|term):`(?:([^`<]*?)\s*<[^`>]*>|([^`]*))`")
    lines[:] = [role.sub(lambda m: m[1] or m[2], line) for line in lines]


_PARAM_LINE = re.compile(r"^(\s*[\w*][\w*, ]* : )(.+)$")
_TRAILING_UNDERSCORE = re.compile(r"\b([A-Za-z]\w*?)_(?=[,)\s]|$)")


def _escape_type_underscores(app, what, name, obj, options, lines):
    for i, line in enumerate(lines):
        match = _PARAM_LINE.match(line)
        if match and "``" not in match[2] and "`" not in match[2]:
            lines[i] = match[1] + _TRAILING_UNDERSCORE.sub(r"\1\\_", match[2])


def _skip_strategy_hooks(app, what, name, obj, skip, options):
    strategy = _strategy_base()
    owner = getattr(app.env, "skp_current_class", None)
    if (strategy is not None and what == "class" and inspect.isclass(owner)
            and issubclass(owner, strategy) and owner is not strategy
            and name in vars(strategy) and not name.startswith("_")):
        return True
    return None


def _strategy_base():
    try:
        return importlib.import_module("skprospective.strategies").Strategy
    except Exception:  # noqa: BLE001
        return None


def _note_class(app, what, name, obj, options, signature, return_annotation):
    if what == "class":
        app.env.skp_current_class = obj


def _validate_known(app, what, name, obj, options, lines):
    known = app.config.skp_known_violations
    if name not in known or what == "module" or _is_data(what, obj):
        return
    app.env.skp_seen_violations = getattr(app.env, "skp_seen_violations", set()) | {name}
    cfg = {"show_class_members": False, "attributes_as_param_list": True}
    doc = get_doc_object(obj, what, "\n".join(lines), config=cfg)
    checks = app.config.numpydoc_validation_checks
    errors = [(code, message) for code, message in validate(doc)["errors"] if code in checks]
    found = {code for code, _ in errors}
    expected = set(known[name])
    for code, message in errors:
        if code not in expected:
            logger.warning("[numpydoc] %s: %s: %s (not in skp_known_violations)",
                           name, code, message)
    for code in sorted(expected - found):
        logger.warning("[skp_docs] %s no longer has %s: delete it from "
                       "skp_known_violations in docs/conf.py", name, code)


def _check_all_seen(app, exception):
    if exception is not None or not getattr(app, "skp_full_read", False):
        return
    seen = getattr(app.env, "skp_seen_violations", set())
    for name in sorted(set(app.config.skp_known_violations) - seen):
        logger.warning("[skp_docs] %s in skp_known_violations is not documented "
                       "(renamed or removed?): delete its entry in docs/conf.py", name)


def _note_full_read(app, env, docnames):
    app.skp_full_read = set(docnames) >= set(env.found_docs)
    if app.skp_full_read:
        env.skp_seen_violations = set()


def _rewrite_links(app, path, text):
    """Links of ``text`` (the Markdown file ``path``) to repository files outside docs/."""
    srcdir = Path(app.srcdir).resolve()
    root = srcdir.parent
    benchmarks = root / "benchmarks"

    def link(match):
        target = match["target"]
        if re.match(r"[a-z]+://|#|mailto:", target):
            return match[0]
        resolved = (path.parent / target.split("#")[0]).resolve()
        if srcdir in resolved.parents or resolved == srcdir or root not in resolved.parents:
            return match[0]  # a page of the site (MyST resolves it), or not ours
        if benchmarks in resolved.parents:
            folder = resolved.relative_to(benchmarks).parts[0]
            if folder in app.config.skp_included_benchmarks and (resolved.is_dir() or (
                    resolved.parent == benchmarks / folder and resolved.name in (
                        "README.md", "results.md", "summary.md"))):
                text = match["text"].replace("`", "") or folder
                return "{ref}`" + text + " <" + benchmark_label(folder) + ">`"
        if resolved.exists():
            shown = match["text"].strip("`") or target
            return f"`{shown}`"
        return match[0]

    return _LINK.sub(link, text)


def _rewrite_included(app, relative_path, parent_docname, content):
    path = (Path(app.srcdir) / relative_path).resolve()
    if path.suffix == ".md":
        content[0] = _rewrite_links(app, path, content[0])


def _rewrite_page(app, docname, source):
    path = Path(app.env.doc2path(docname))
    if path.suffix == ".md":
        source[0] = _rewrite_links(app, path.resolve(), source[0])


def setup(app):
    app.add_config_value("skp_known_violations", {}, "env")
    app.add_config_value("skp_included_benchmarks", (), "env")
    app.add_config_value("skp_offline", False, "env")
    # Before numpydoc (priority 500) turns the docstring into reST, and after it.
    app.connect("autodoc-process-docstring", _offline_sklearn_roles, priority=390)
    app.connect("autodoc-process-docstring", _escape_type_underscores, priority=391)
    app.connect("autodoc-process-docstring", _document_data, priority=395)
    app.connect("autodoc-process-docstring", _validate_known, priority=400)
    app.connect("autodoc-process-docstring", _restore_checks, priority=600)
    app.connect("autodoc-process-signature", _note_class)
    app.connect("autodoc-skip-member", _skip_strategy_hooks)
    app.connect("env-before-read-docs", _note_full_read)
    app.connect("build-finished", _check_all_seen)
    app.connect("include-read", _rewrite_included)
    app.connect("source-read", _rewrite_page)
    return {"version": "1", "parallel_read_safe": False, "parallel_write_safe": True}
