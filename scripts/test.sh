#!/usr/bin/env bash
# Every test: Rust (workspace, clippy, fmt), the FMU tests with fmpy and the Python
# package's tests (both in .venv).
# Usage: bash scripts/test.sh     (CI: .ci/run calls this)
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo clippy -D warnings"
cargo clippy --workspace --all-targets --release -- -D warnings
echo "== cargo test --workspace"
cargo test --workspace --release
if [ -f scripts/test-fmu.sh ]; then
  echo "== FMU tests (fmpy)"
  bash scripts/test-fmu.sh
fi
if [ -f scripts/test-python.sh ]; then
  echo "== Python package tests (uav_erg: PyO3, Ray, RotorPy)"
  bash scripts/test-python.sh
fi
echo "== all tests passed"
