#!/usr/bin/env bash
# All set-up, then lint and the test suite. The README's test command.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/_env.sh
install_project test
python -m ruff check .
python -m pytest -q --durations=25  # the slowest tests, for keeping CI short
