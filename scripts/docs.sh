#!/usr/bin/env bash
# All set-up, then the documentation as CI builds it: Sphinx with every warning an
# error, the example gallery executed, offline (no intersphinx inventories); then the
# built site is opened in headless Chromium (tests/docs/test_site.py).
# The README's docs command. The site is docs/_build/html/index.html.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/_env.sh
install_project test   # the test extra includes the docs extra (Sphinx, sphinx-gallery, ...)
if ! command -v chromium >/dev/null 2>&1; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        apt-get update -q && apt-get install -y -q chromium
    else
        echo "headless Chromium is needed for the site check: apt-get install -y chromium" >&2
    fi
fi
export MPLBACKEND=Agg
export SKPROSPECTIVE_DOCS_OFFLINE=1
# A fresh HTML tree and API pages; examples whose script did not change keep their
# figures (sphinx-gallery reruns only changed ones; CI starts from a clean clone).
rm -rf docs/_build/html docs/_build/doctrees docs/generated
start=$(date +%s)
python -m sphinx -W --keep-going -b html docs docs/_build/html
echo "documentation built in $(( $(date +%s) - start )) s: docs/_build/html/index.html"
SKPROSPECTIVE_SITE_REQUIRED=1 python -m pytest -q tests/docs
