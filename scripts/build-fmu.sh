#!/usr/bin/env bash
# Build both FMI 2.0 co-simulation FMUs:
#   <target dir>/fmu/uav_erg_controller.fmu and <target dir>/fmu/uav_plant.fmu
# (<target dir> is cargo's: ./target, or $CARGO_TARGET_DIR / .cargo/config if set).
# Each FMU holds modelDescription.xml and documentation/index.html generated from the
# model's variable table (uav-erg-fmu package) and binaries/linux64/<modelIdentifier>.so.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

if [ "$(uname -s)-$(uname -m)" != "Linux-x86_64" ]; then
  echo "build-fmu.sh: FMI 2.0 platform linux64 means Linux x86_64; this is $(uname -s)-$(uname -m)" >&2
  exit 1
fi

cargo build --release --locked -p uav-erg-controller-fmu -p uav-plant-fmu -p uav-erg-fmu-models

TARGET_DIR="$(cargo metadata --format-version 1 --no-deps --locked |
  python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')"
OUT="$TARGET_DIR/fmu"
STAGE="$OUT/stage"
rm -rf "$STAGE"
mkdir -p "$OUT"
"$TARGET_DIR/release/uav-erg-fmu" package "$STAGE"

for id in uav_erg_controller uav_plant; do
  mkdir -p "$STAGE/$id/binaries/linux64"
  cp "$TARGET_DIR/release/lib$id.so" "$STAGE/$id/binaries/linux64/$id.so"
  # release builds carry debug info (profile.release debug = 1): 14 MB -> ~1 MB
  if command -v strip >/dev/null; then strip --strip-debug "$STAGE/$id/binaries/linux64/$id.so"; fi
  rm -f "$OUT/$id.fmu"
  (cd "$STAGE/$id" && python3 -m zipfile -c "$OUT/$id.fmu" modelDescription.xml binaries documentation)
  echo "built $OUT/$id.fmu"
done
