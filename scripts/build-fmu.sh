#!/usr/bin/env bash
# Build both co-simulation FMUs in FMI 2.0 and FMI 3.0:
#   <target dir>/fmu/uav_erg_controller.fmu, <target dir>/fmu/uav_plant.fmu       (FMI 2.0)
#   <target dir>/fmu/fmi3/uav_erg_controller.fmu, <target dir>/fmu/fmi3/uav_plant.fmu (FMI 3.0)
# (<target dir> is cargo's: ./target, or $CARGO_TARGET_DIR / .cargo/config if set).
# Each FMU holds modelDescription.xml and documentation/index.html generated from the
# model's variable table (uav-erg-fmu package) and the binary, which exports both
# standards' functions: binaries/linux64/<id>.so (FMI 2.0), binaries/x86_64-linux/<id>.so
# (FMI 3.0). Also <target dir>/fmu/uav_erg_closed_loop.ssp: the FMI 2.0 pair wired as an
# SSP 1.0 system with the paper scenario's parameter sets.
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

mkdir -p "$OUT/fmi3"
# stage dir : platform folder : output dir
for variant in "$STAGE:linux64:$OUT" "$STAGE/fmi3:x86_64-linux:$OUT/fmi3"; do
  IFS=: read -r stage platform out <<<"$variant"
  for id in uav_erg_controller uav_plant; do
    mkdir -p "$stage/$id/binaries/$platform"
    cp "$TARGET_DIR/release/lib$id.so" "$stage/$id/binaries/$platform/$id.so"
    # release builds carry debug info (profile.release debug = 1): 14 MB -> ~1 MB
    if command -v strip >/dev/null; then strip --strip-debug "$stage/$id/binaries/$platform/$id.so"; fi
    rm -f "$out/$id.fmu"
    (cd "$stage/$id" && python3 -m zipfile -c "$out/$id.fmu" modelDescription.xml binaries documentation)
    echo "built $out/$id.fmu"
  done
done

# The SSP system of the closed loop: SystemStructure.ssd and the paper parameter sets
# generated from the tables (uav-erg-fmu ssp), with the FMI 2.0 FMUs as resources.
SSP_STAGE="$STAGE/ssp"
"$TARGET_DIR/release/uav-erg-fmu" ssp "$SSP_STAGE"
cp "$OUT/uav_erg_controller.fmu" "$OUT/uav_plant.fmu" "$SSP_STAGE/resources/"
rm -f "$OUT/uav_erg_closed_loop.ssp"
(cd "$SSP_STAGE" && python3 -m zipfile -c "$OUT/uav_erg_closed_loop.ssp" SystemStructure.ssd resources)
echo "built $OUT/uav_erg_closed_loop.ssp"
# The same system in OSP's own format, beside the FMI 2.0 FMUs it names.
cp "$SSP_STAGE/OspSystemStructure.xml" "$OUT/OspSystemStructure.xml"
echo "built $OUT/OspSystemStructure.xml"
