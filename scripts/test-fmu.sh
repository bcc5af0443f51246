#!/usr/bin/env bash
# The FMU tests: build both FMUs (FMI 2.0 and FMI 3.0), `fmpy validate` all four, run the fmpy tests (pytest
# fmu/tests). Works on a fresh machine: creates the repo-root .venv if missing and
# installs the pinned fmu/requirements-test.txt into it.
# Usage: bash scripts/test-fmu.sh      (scripts/test.sh calls it; honours CARGO_TARGET_DIR)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

VENV="${UAV_ERG_VENV:-$ROOT/.venv}"  # override for a throw-away venv
if [ ! -x "$VENV/bin/python" ]; then
  echo "== creating $VENV"
  python3 -m venv "$VENV"
fi
PY="$VENV/bin/python"
echo "== pip install -r fmu/requirements-test.txt"
"$PY" -m pip install --quiet --disable-pip-version-check -r fmu/requirements-test.txt

echo "== build the FMUs"
bash scripts/build-fmu.sh

TARGET_DIR="$(cargo metadata --format-version 1 --no-deps --locked |
  "$PY" -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')"
export CARGO_TARGET_DIR="$TARGET_DIR"
export UAV_ERG_FMU_DIR="$TARGET_DIR/fmu"

for fmu in "$UAV_ERG_FMU_DIR"/{,fmi3/}{uav_erg_controller,uav_plant}.fmu; do
  echo "== fmpy validate $fmu"
  out="$("$VENV/bin/fmpy" validate "$fmu" 2>&1)" || { echo "$out"; echo "fmpy validate failed: $fmu" >&2; exit 1; }
  echo "$out"
  if ! grep -q "No problems found" <<<"$out"; then
    echo "fmpy validate reported problems: $fmu" >&2
    exit 1
  fi
done

echo "== pytest fmu/tests"
"$PY" -m pytest -q fmu/tests "$@"

# Leak check of both binaries through their C symbols (the counting-allocator test
# fmu/controller/tests/leak.rs runs with cargo test; this is the valgrind one).
if [ "${UAV_ERG_SKIP_VALGRIND:-0}" = 1 ]; then
  echo "== valgrind leak check skipped (UAV_ERG_SKIP_VALGRIND=1)"
elif ! command -v valgrind >/dev/null; then
  echo "== valgrind leak check skipped (valgrind is not installed)"
else
  echo "== valgrind: 1000 instantiate/free cycles of each FMU binary (FMI 2.0), 100 (FMI 3.0)"
  cargo build --release --locked -p uav-erg-controller-fmu --example valgrind_cycles
  VG=(valgrind -q --keep-debuginfo=yes --suppressions=fmu/valgrind.supp --leak-check=full
      --errors-for-leak-kinds=definite,indirect --error-exitcode=1)
  "${VG[@]}" "$TARGET_DIR/release/examples/valgrind_cycles" 1000
  # the check must see a leak when there is one (one FMU state not freed per cycle)
  if "${VG[@]}" "$TARGET_DIR/release/examples/valgrind_cycles" 3 leak >/dev/null 2>&1; then
    echo "valgrind did not report the deliberate leak: the leak check is blind" >&2
    exit 1
  fi
  echo "valgrind: no leak (and the deliberate leak was reported)"
fi
