#!/usr/bin/env bash
# The RotorPy cross-check of the quadrotor plant: install harness/tests/rotorpy/requirements.txt
# into the repo-root .venv (created if missing), build the `quad_open_loop` example,
# run pytest harness/tests/rotorpy.
# Usage: bash scripts/test-quad.sh [pytest args]   (scripts/test.sh calls it; honours CARGO_TARGET_DIR)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

VENV="${UAV_ERG_VENV:-$ROOT/.venv}"  # override for a throw-away venv
if [ ! -x "$VENV/bin/python" ]; then
  echo "== creating $VENV"
  python3 -m venv "$VENV"
fi
PY="$VENV/bin/python"
echo "== pip install -r harness/tests/rotorpy/requirements.txt"
"$PY" -m pip install --quiet --disable-pip-version-check -r harness/tests/rotorpy/requirements.txt
echo "== build the quad_open_loop example"
cargo build --release --locked -p uav-erg-harness --example quad_open_loop
echo "== pytest harness/tests/rotorpy (quadrotor plant vs RotorPy)"
"$PY" -m pytest -q harness/tests/rotorpy "$@"
