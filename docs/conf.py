"""Sphinx configuration of the skprospective documentation.

Build (see "Building the documentation" in ``getting_started.md``)::

    bash scripts/docs.sh                                        # offline, as CI does
    python -m sphinx -W -b html docs docs/_build/html           # online (intersphinx)

Offline (no network: CI, the project machines) set ``SKPROSPECTIVE_DOCS_OFFLINE=1`` or
pass ``-t offline``: the inventories of scikit-learn, skorch, torch, numpy and
python-can are then not fetched and references to them render as plain text.
``-D plot_gallery=0`` skips running the gallery (quick checks of the text only).
"""

import os
import re
import sys
import warnings
from pathlib import Path

import skprospective

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))  # skp_docs, the project's own checks

# -- project ---------------------------------------------------------------------------

project = "skprospective"
author = "skprospective developers"
copyright = "skprospective developers"  # noqa: A001 (Sphinx's name)
release = skprospective.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "skp_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = [
    "_build",
    "**.ipynb_checkpoints",
    # Sphinx-gallery's zipped/py copies and the per-example md5/pickle files.
    "auto_examples/**/*.py",
    "auto_examples/**/*.ipynb",
    "auto_examples/**/*.zip",
]
templates_path = ["_templates"]
nitpicky = True
default_role = "py:obj"

# -- offline switch --------------------------------------------------------------------

OFFLINE = os.environ.get("SKPROSPECTIVE_DOCS_OFFLINE", "") not in ("", "0") or (
    "tags" in globals() and tags.has("offline")  # noqa: F821 (Sphinx injects `tags`)
)

intersphinx_mapping = {
    "python": ("https://docs.python.org/3", None),
    "numpy": ("https://numpy.org/doc/stable/", None),
    "scipy": ("https://docs.scipy.org/doc/scipy/", None),
    "pandas": ("https://pandas.pydata.org/docs/", None),
    "sklearn": ("https://scikit-learn.org/stable/", None),
    "skorch": ("https://skorch.readthedocs.io/en/stable/", None),
    "torch": ("https://docs.pytorch.org/docs/stable/", None),
    "matplotlib": ("https://matplotlib.org/stable/", None),
    "can": ("https://python-can.readthedocs.io/en/stable/", None),
}
#: Packages whose objects the docs refer to through intersphinx.
EXTERNAL = ("python", "builtins", "numpy", "np", "scipy", "pandas", "pd", "sklearn",
            "skorch", "torch", "matplotlib", "can", "cantools", "nolds", "dask", "joblib",
            "pathlib", "os", "collections", "typing", "dataclasses", "argparse")
skp_offline = OFFLINE
if OFFLINE:
    # The inventories cannot be fetched: references to those packages stay plain text.
    # The nitpicky check keeps catching broken references to this package's own objects.
    intersphinx_mapping = {}
    nitpick_ignore_regex = [
        (r"py:.*", rf"({'|'.join(EXTERNAL)})(\..*)?"),
    ]
else:
    nitpick_ignore_regex = []
# To be fixed, owners busy: run_grid's docstring (evaluation/_grid.py) refers to its
# private module's ``COLUMNS`` as :data:; exactly that reference is not checked.
nitpick_ignore = [("py:data", "COLUMNS")]
# Words numpydoc type descriptions use that are not objects ("array-like of shape ...").
nitpick_ignore_regex += [
    (r"py:.*", r"(array-like|array|ndarray|int|float|str|bool|dict|list|tuple|callable|"
               r"None|object|optional|default|shape|of|or|path-like|file-like)"),
]

# -- autodoc / autosummary / numpydoc ----------------------------------------------------

autosummary_generate = True
autosummary_imported_members = True
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"
autoclass_content = "class"
add_module_names = False

numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = True
numpydoc_xref_param_type = False

# Every public docstring is validated; any violation is a warning, so `-W` fails.
#   GL08 no docstring of its own (a documented method that only inherits one)
#   SS01 no summary line
#   PR01 a parameter of the signature is not documented
#   PR02 a documented parameter is not in the signature
#   PR03 parameters documented in another order than the signature's
#   RT01 no Returns section although the function returns something
#   YD01 no Yields section for a generator
numpydoc_validation_checks = {"GL08", "SS01", "PR01", "PR02", "PR03", "RT01", "YD01"}

# To be fixed, owners busy: the violations in files the documentation work could not
# edit (estimators/, deploy/, cli/, simulation/_couplings.py and _rollout.py,
# evaluation/_grid.py, the in-progress evaluation/_scenarios.py, the package's
# __init__.py), by exact object and exact check code (SS01 for public data: no ``#:``
# comment where it is assigned). These objects are excluded from numpydoc's own
# validation; docs/_ext/skp_docs.py validates them itself and fails the build on any
# *other* violation, and on an entry that no longer applies (fixed: delete it here).
skp_known_violations = {}

numpydoc_validation_exclude = {rf"^{re.escape(name)}$" for name in skp_known_violations}

# -- sphinx-gallery ----------------------------------------------------------------------

sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"(__init__|/_)",
    # Plain strings (not sorter objects), so the configuration can be cached.
    "subsection_order": [
        f"../examples/{name}" for name in (
            "getting_started", "continual_learning", "datasets", "evaluation",
            "closed_loop", "deployment")
    ],
    "within_subsection_order": "FileNameSortKey",
    "backreferences_dir": "generated/backreferences",
    "doc_module": ("skprospective",),
    "inspect_global_variables": True,
    "remove_config_comments": True,
    "min_reported_time": 0,
    "show_memory": False,
    "abort_on_example_error": False,
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "matplotlib_animations": False,
    "default_thumb_file": None,
    "image_srcset": [],
    "capture_repr": ("_repr_html_", "__repr__"),
}

# -- HTML --------------------------------------------------------------------------------

html_theme = "pydata_sphinx_theme"
html_title = f"skprospective {release}"
html_static_path = ["_static"]
html_css_files = ["skprospective.css"]
html_show_sourcelink = False
html_theme_options = {
    "navbar_align": "left",
    "header_links_before_dropdown": 6,
    "show_toc_level": 2,
    "navigation_with_keys": False,
    "secondary_sidebar_items": ["page-toc", "sg_download_links", "sg_launcher_links"],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
    "icon_links": [],
}
html_sidebars = {"index": [], "changelog": []}

# -- MyST --------------------------------------------------------------------------------

myst_enable_extensions = ["colon_fence", "deflist", "dollarmath"]
myst_heading_anchors = 3

warnings.filterwarnings("ignore", category=UserWarning,
                        message="Matplotlib is currently using agg")


#: Benchmark folders whose files ``benchmarks.md`` includes (links to them become links
#: to their section; ``tests/docs`` checks that every result file is included).
skp_included_benchmarks = ("backbones", "training_speed", "epic_floor", "deploy", "robustness",
                           "closed_loop", "strategies", "ewc_scale")
