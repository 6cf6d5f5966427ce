# Sourced by the README scripts: run in the active virtual environment, or in the
# project's own .venv (created on first use), never in the system Python.
# Python 3.11 is the supported (and CI-tested) version: torch==2.13.0's CPU build is
# only provided for it on the project machines.
PYTHON=${PYTHON:-python3}
if [ -z "${VIRTUAL_ENV:-}" ]; then
    if [ ! -x .venv/bin/python ]; then
        echo "creating the project's virtual environment in .venv/ ($("$PYTHON" --version))"
        "$PYTHON" -m venv .venv
    fi
    # shellcheck disable=SC1091
    . .venv/bin/activate
fi
python -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' || {
    echo "skprospective needs Python 3.11 (found $(python --version)); set PYTHON=python3.11" >&2
    exit 1
}
install_project() {  # install_project [EXTRAS]: the package, editable, with those extras
    python -m pip install --quiet --disable-pip-version-check -e ".${1:+[$1]}"
}
