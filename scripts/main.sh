#!/usr/bin/env bash
# All set-up, then the main job on the bundled real gait data. The README's main command.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/_env.sh
install_project ""
skprospective demo "$@"
