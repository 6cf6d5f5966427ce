#!/usr/bin/env bash
# All set-up, then the main job: `skprospective reproduce --quick` tests every claim of the
# paper on the bundled real gait data (OpenCap), over 3 seeds, writes the report into
# skprospective-report/ (open report.html in any browser, offline) and prints the verdict
# table at the end. About 3 minutes on 2 cores after the set-up. Extra arguments go to the
# command, e.g. `bash scripts/main.sh --out /tmp/report` or `--jobs 4`.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/_env.sh
install_project ""
skprospective reproduce --quick "$@"
