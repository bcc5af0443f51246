#!/usr/bin/env bash
# Every test: Rust (workspace, clippy, fmt), the FMU tests with fmpy and the Python
# package's tests (both in .venv).
# Usage: bash scripts/test.sh     (CI: .ci/run calls this)
set -euo pipefail
cd "$(dirname "$0")/.."
START=$(date +%s)
# each section with the time since the start, so that a CI log shows where the time goes
section() { echo "== [$(( $(date +%s) - START )) s] $*"; }
section "cargo fmt --check"
cargo fmt --all -- --check
cargo fmt --manifest-path nostd-check/Cargo.toml -- --check
section "cargo clippy -D warnings"
cargo clippy --workspace --all-targets --release -- -D warnings
section "cargo test --workspace"
cargo test --workspace --release
section "no_std core: a design blob from the CLI flown without std (nostd-check), bare-metal build"
cargo build --release -p uav-erg --no-default-features
cargo clippy --release -p uav-erg --no-default-features -- -D warnings
cargo run --release -q --bin uav-erg -- design scenarios/paper.toml --plant ideal --emit bin --out target/paper.design.bin
UAV_ERG_DESIGN_BLOB="$PWD/target/paper.design.bin" CARGO_TARGET_DIR=target/nostd \
  cargo test --release --manifest-path nostd-check/Cargo.toml
CARGO_TARGET_DIR=target/nostd cargo clippy --release --manifest-path nostd-check/Cargo.toml --all-targets -- -D warnings
if rustup target add thumbv7em-none-eabihf >/dev/null 2>&1; then
  CARGO_TARGET_DIR=target/nostd cargo build --release --manifest-path nostd-check/Cargo.toml --target thumbv7em-none-eabihf
else
  echo "(thumbv7em-none-eabihf not installable here: bare-metal build skipped)"
fi
section "cargo doc -D warnings"
RUSTDOCFLAGS="-D warnings" cargo doc --release --no-deps --workspace
if [ -f scripts/test-fmu.sh ]; then
  section "FMU tests (fmpy)"
  bash scripts/test-fmu.sh
fi
if [ -f scripts/test-python.sh ]; then
  section "Python package tests (uav_erg: PyO3, Ray, RotorPy; Rerun recordings: python/tests/test_rerun.py builds the rerun feature)"
  bash scripts/test-python.sh
fi
if [ -f scripts/test-quad.sh ]; then
  section "quadrotor plant vs RotorPy"
  bash scripts/test-quad.sh
fi
section "mutation sample: 8 seeded mutants of the ERG's safety logic against tests/safety_logic.rs (scripts/mutants.sh --ci, docs/mutants.md)"
bash scripts/mutants.sh --ci
section "all tests passed"
