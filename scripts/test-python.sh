#!/usr/bin/env bash
# The Python package's tests: install python/requirements-test.txt and the package
# itself (`pip install ./python`, maturin as the PEP 517 backend, built from this
# checkout) into the repo-root .venv (created if missing), then pytest python/tests.
# Usage: bash scripts/test-python.sh [pytest args]   (scripts/test.sh calls it)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

VENV="${UAV_ERG_VENV:-$ROOT/.venv}"  # override for a throw-away venv
if [ ! -x "$VENV/bin/python" ]; then
  echo "== creating $VENV"
  python3 -m venv "$VENV"
fi
PY="$VENV/bin/python"
export PATH="$VENV/bin:$PATH"  # the maturin executable of the build backend
echo "== pip install -r python/requirements-test.txt"
"$PY" -m pip install --quiet --disable-pip-version-check -r python/requirements-test.txt
echo "== pip install ./python (maturin build of the extension module)"
# maturin is in the venv: no isolated build environment to download it into
"$PY" -m pip install --quiet --disable-pip-version-check --no-build-isolation \
  --force-reinstall --no-deps ./python
echo "== pytest python/tests"
"$PY" -m pytest -q python/tests "$@"
