#!/usr/bin/env bash
# Creates (or reuses) the project's Python virtualenv at .venv with numpy, for checking datasets.
# Usage: scripts/python-env.sh [extra pip packages...]; prints the venv's python path.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${SISL_VENV:-.venv}
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv" >&2
fi
"$venv/bin/python" -m pip install -q --disable-pip-version-check numpy "$@" >&2
echo "$venv/bin/python"
