#!/usr/bin/env bash
# The screenshot of a Rerun recording in docs/rerun.md (docs/figures/rerun_paper_trajectory.png):
# fly the trajectory-margins paper flight on the quadrotor plant with `--rerun` (the
# `rerun` cargo feature), then open it in rerun-sdk's native viewer under Xvfb (software
# Vulkan, mesa's llvmpipe) with the layout of scripts/rerun_blueprint.py and save a
# screenshot. Needs .venv with python/requirements-test.txt (scripts/test-python.sh) and
# `apt-get install -y xvfb xauth mesa-vulkan-drivers` (and xdotool).
# Usage: bash scripts/rerun-screenshot.sh [OUT.png]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
VENV="${UAV_ERG_VENV:-$ROOT/.venv}"
PNG="${1:-docs/figures/rerun_paper_trajectory.png}"
DIR="target/rerun-screenshot"
cargo run --release -q -p uav-erg-harness --features rerun --bin uav-erg -- \
  fly scenarios/paper_trajectory.toml --plant quadrotor --rerun --no-figures --out "$DIR"
export RERUN_ANALYTICS=0
# the first 7 s (the vehicle beside the sphere): the layout plays it to its end at once
rm -rf "$DIR/split" && mkdir -p "$DIR/split"
"$VENV/bin/rerun" rrd split -o "$DIR/split" --timeline sim_time -t 7000000000 "$DIR/flight.rrd"
"$VENV/bin/python" scripts/rerun_blueprint.py "$DIR/layout.rbl"
# the pointer moved off the views (xdotool, if installed) so that no hover tooltip shows
xvfb-run -a -s "-screen 0 1920x1080x24" sh -c '
  (sleep 5; command -v xdotool >/dev/null && xdotool mousemove 1900 1070) &
  exec "$0" "$1" "$2" --screenshot-to "$3" --window-size 1600x900' \
  "$VENV/bin/rerun" "$DIR"/split/flight_0ns__7s.rrd "$DIR/layout.rbl" "$PNG"
# the viewer renders at scale 2: halve it (Pillow, a rerun-sdk dependency) to ~0.6 MB
"$VENV/bin/python" -c '
import sys
from PIL import Image
im = Image.open(sys.argv[1]).convert("RGB")
im.resize((im.width // 2, im.height // 2), Image.LANCZOS).save(sys.argv[1], optimize=True)' "$PNG"
echo "-> $PNG"
