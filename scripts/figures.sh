#!/usr/bin/env bash
# Regenerate the figures (README.md, docs/) and flight figures: the paper flight on both plants
# (and with the ERG off), every scenario's summary line; PNGs copied to docs/figures/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
cargo build --release --locked --bin uav-erg
BIN="$(cargo metadata --format-version 1 --no-deps --locked |
  python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')/release/uav-erg"
mkdir -p docs/figures
"$BIN" fly scenarios/paper.toml --plant ideal --out out/paper
"$BIN" fly scenarios/paper.toml --plant rapier --out out/paper-rapier
"$BIN" fly scenarios/paper.toml --plant ideal --no-erg --out out/paper-no-erg
for f in top_view constraints tracking; do
  cp "out/paper/$f.png" "docs/figures/paper_$f.png"
done
cp out/paper-no-erg/top_view.png docs/figures/paper_no_erg_top_view.png
"$BIN" fly scenarios/goal_in_sphere.toml --plant rapier --no-erg --out out/goal_in_sphere-rapier-no-erg
cp out/goal_in_sphere-rapier-no-erg/constraints.png docs/figures/goal_in_sphere_no_erg_constraints.png
# the motor-level quadrotor (docs/plants.md "Quadrotor plant"): nominal 1 ms motors, 30 ms motors
# with re-chosen gains, and 30 ms motors with the paper's gains (phase margin 10 deg)
"$BIN" fly scenarios/paper.toml --plant quadrotor --out out/paper-quadrotor
"$BIN" fly scenarios/paper_motors30.toml --plant quadrotor --out out/paper_motors30-quadrotor
mkdir -p out/tmp
sed 's/tau_m = 0.001/tau_m = 0.03/; s/name = "paper"/name = "paper_motors30_paper_gains"/' \
  scenarios/paper.toml > out/tmp/paper_motors30_paper_gains.toml
"$BIN" fly out/tmp/paper_motors30_paper_gains.toml --plant quadrotor --out out/paper_motors30_paper_gains-quadrotor
cp out/paper-quadrotor/rotors.png docs/figures/quad_paper_rotors.png
cp out/paper_motors30-quadrotor/rotors.png docs/figures/quad_paper_motors30_rotors.png
cp out/paper_motors30-quadrotor/constraints.png docs/figures/quad_paper_motors30_constraints.png
# the paper flight in 8 m/s wind (docs/robustness.md): shipped, and without the robust margin
"$BIN" fly scenarios/paper_wind.toml --plant quadrotor --out out/paper_wind-quadrotor
sed 's/^disturbance_accel_max = .*/disturbance_accel_max = 0.0/; s/name = "paper_wind"/name = "paper_wind_no_margin"/' \
  scenarios/paper_wind.toml > out/tmp/paper_wind_no_margin.toml
"$BIN" fly out/tmp/paper_wind_no_margin.toml --plant quadrotor --out out/paper_wind_no_margin-quadrotor
cp out/paper_wind-quadrotor/top_view.png docs/figures/paper_wind_top_view.png
cp out/paper_wind-quadrotor/constraints.png docs/figures/paper_wind_constraints.png
cp out/paper_wind_no_margin-quadrotor/top_view.png docs/figures/paper_wind_no_margin_top_view.png
# a silent rotor fault with the fault-tolerant controller (docs/robustness.md "Fault tolerance")
"$BIN" fly scenarios/paper_rotor_fault.toml --plant quadrotor --out out/paper_rotor_fault-quadrotor
cp out/paper_rotor_fault-quadrotor/limits.png docs/figures/paper_rotor_fault_limits.png
# every scenario's summary line: on every plant, the disturbed ones (wind, faults: the
# rotors are the quadrotor's) on the quadrotor only; robustness.toml is a class file
for s in scenarios/*.toml; do
  [ "$(basename "$s")" = robustness.toml ] && continue
  plants="ideal rapier quadrotor"
  if grep -q '^\[wind\]\|^\[\[faults\]\]' "$s"; then plants=quadrotor; fi
  for p in $plants; do
    "$BIN" fly "$s" --plant "$p" --no-figures --out "out/$(basename "$s" .toml)-$p"
  done
done
