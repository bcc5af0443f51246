"""The Rerun recording of a flight (issue 22, SPEC section 18, README "Seeing a flight
in 3-D"): `uav-erg fly scenarios/paper_trajectory.toml --plant quadrotor --rerun`
built with the `rerun` cargo feature writes DIR/flight.rrd; read back with the
rerun-sdk of python/requirements-test.txt (its `rerun rrd verify` / `rrd print` CLI
and `rerun.chunk.RrdReader`), it has the entity tree of SPEC section 18, the vehicle
positions of trajectory.csv (same count, same values to 1e-9: `plots/position` holds
them in f64, the pose's f32 translation to 1e-5) and the trajectory margins'
prediction strips. Without the feature, `--rerun` exits 2 with the line that says how
to enable it.

The feature's binary is built into the shared target directory and copied aside
(the binary without the feature, conftest's `cli()`, has the same path there)."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, cli_error

pytest.importorskip("rerun", reason="rerun-sdk (python/requirements-test.txt)")
from rerun.chunk import RrdReader  # noqa: E402

SCENARIO = REPO / "scenarios" / "paper_trajectory.toml"
RERUN = Path(sys.executable).with_name("rerun")  # the viewer/CLI of rerun-sdk


def _build_rerun_cli(dest: Path) -> Path:
    """`cargo build --release -p uav-erg-harness --features rerun`, the binary copied
    to dest (the next build without the feature replaces target/release/uav-erg)."""
    out = subprocess.run(
        ["cargo", "build", "--release", "--locked", "-q", "-p", "uav-erg-harness",
         "--features", "rerun", "--bin", "uav-erg", "--message-format=json"],
        cwd=REPO, check=True, capture_output=True, text=True,
    ).stdout
    exe = None
    for line in out.splitlines():
        msg = json.loads(line)
        if msg.get("reason") == "compiler-artifact" and msg.get("executable"):
            exe = msg["executable"]
    assert exe, "cargo built no uav-erg executable"
    shutil.copy2(exe, dest)
    return dest


@pytest.fixture(scope="module")
def flight(tmp_path_factory) -> Path:
    """DIR of `fly paper_trajectory --plant quadrotor --rerun --no-figures`."""
    if not (os.environ.get("UAV_ERG_RERUN_CLI") or os.environ.get("UAV_ERG_RERUN_TEST") == "1"):
        # the feature's cold build adds ~20 min to the suite (README "Seeing a flight in
        # 3-D"): opt in with UAV_ERG_RERUN_TEST=1, or give a built binary
        pytest.skip("set UAV_ERG_RERUN_TEST=1 (builds the rerun feature) or UAV_ERG_RERUN_CLI")
    tmp = tmp_path_factory.mktemp("rerun")
    exe = Path(os.environ.get("UAV_ERG_RERUN_CLI") or _build_rerun_cli(tmp / "uav-erg"))
    out = tmp / "out"
    p = subprocess.run(
        [str(exe), "fly", str(SCENARIO), "--plant", "quadrotor", "--rerun", "--no-figures",
         "--out", str(out)],
        cwd=REPO, capture_output=True, text=True,
    )
    assert p.returncode == 0, p.stderr
    assert (out / "flight.rrd").is_file(), p.stdout
    return out


def _rerun(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    return subprocess.run([str(RERUN), *args], capture_output=True, text=True, env=env)


def _rows(chunks, entity: str, field: str) -> list[tuple[int, list]]:
    """(sim_time [ns], value) of one component column of an entity's temporal chunks,
    in time order (`field`: the column name's tail, e.g. "Scalars:scalars")."""
    rows = []
    for ch in chunks:
        if ch.entity_path != entity or ch.is_static:
            continue
        rb = ch.to_record_batch()
        names = rb.schema.names
        col = next(n for n in names if n.endswith(field))
        t = rb.column(names.index("sim_time")).cast("int64").to_pylist()
        v = rb.column(names.index(col)).to_pylist()
        rows += [(ti, vi) for ti, vi in zip(t, v) if vi is not None]
    return sorted(rows, key=lambda r: r[0])


def _series(chunks, entity: str, field: str) -> tuple[np.ndarray, np.ndarray]:
    """[`_rows`] as (sim_time [s], values): a one-instance row (a pose) as its instance."""
    rows = _rows(chunks, entity, field)
    t = np.array([r[0] for r in rows], dtype=np.int64) * 1e-9
    v = np.array([r[1][0] if len(r[1]) == 1 else r[1] for r in rows], dtype=float)
    return t, v


@pytest.fixture(scope="module")
def chunks(flight):
    return list(RrdReader(flight / "flight.rrd").stream())


def test_verify(flight):
    p = _rerun("rrd", "verify", str(flight / "flight.rrd"))
    assert p.returncode == 0, p.stdout + p.stderr


def test_entity_paths(flight):
    p = _rerun("rrd", "print", str(flight / "flight.rrd"))
    assert p.returncode == 0, p.stderr
    paths = {tok for line in p.stdout.splitlines() for tok in line.split() if tok.startswith("/")}
    want = {"/world", "/world/walls/1", "/world/spheres/1", "/world/target", "/world/start",
            "/world/vehicle", "/world/vehicle/body", "/world/w", "/world/path",
            "/world/prediction", "/plots/position", "/plots/delta_w", "/plots/delta_theta",
            "/plots/thrust", "/plots/torque", "/plots/attitude", "/plots/rotors",
            "/plots/distance/wall", "/plots/distance/obstacle",
            *{f"/world/vehicle/rotors/{i}" for i in range(1, 5)}}
    assert want <= paths, sorted(want - paths)


def _trajectory(flight: Path) -> tuple[np.ndarray, np.ndarray]:
    with open(flight / "trajectory.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["t"]) for r in rows])
    p = np.array([[float(r[c]) for c in ("p_x", "p_y", "p_z")] for r in rows])
    return t, p


def test_positions_equal_trajectory_csv(flight, chunks):
    t, p = _trajectory(flight)
    tp, pos = _series(chunks, "/plots/position", "Scalars:scalars")
    assert pos.shape == p.shape
    # sim_time is stored in whole nanoseconds
    np.testing.assert_allclose(tp, t, atol=1e-9, rtol=0)
    np.testing.assert_allclose(pos, p, atol=1e-9, rtol=0)
    # the pose itself (f32 in the viewer): one per sample too
    _, tr = _series(chunks, "/world/vehicle", "Transform3D:translation")
    assert tr.shape == p.shape
    np.testing.assert_allclose(tr, p, atol=1e-5 * (1 + np.abs(p).max()), rtol=0)


def test_prediction_strips(flight, chunks):
    t, _ = _trajectory(flight)
    rows = _rows(chunks, "/world/prediction", "LineStrips3D:strips")
    # one strip every 10th sample (output::rerun::Decimation::default)
    assert len(rows) == (len(t) + 9) // 10
    assert all(len(v) == 1 and len(v[0]) >= 2 for _, v in rows)
    # each starts at the sample's position (f32)
    _, p = _trajectory(flight)
    starts = np.array([v[0][0] for _, v in rows])
    np.testing.assert_allclose(starts, p[::10], atol=1e-4, rtol=0)
    colors = _rows(chunks, "/world/prediction", "LineStrips3D:colors")
    assert len(colors) == len(rows)


def test_without_the_feature_exits_2():
    msg = cli_error("fly", SCENARIO, "--rerun", "--no-figures", "--out", REPO / "target" / "rerun-none")
    assert "--rerun needs the `rerun` feature" in msg and "--features rerun" in msg
    assert "\n" not in msg


def test_python_fly_writes_the_same_recording(tmp_path):
    """`uav_erg.fly(..., rerun=path)`: the Rust writer when the extension module has the
    `rerun` feature (`uav_erg.HAS_RERUN`), else a UavErgError naming the rebuild."""
    uav_erg = pytest.importorskip("uav_erg")
    s = uav_erg.Scenario.from_file(SCENARIO)
    rrd = tmp_path / "py.rrd"
    if not uav_erg.HAS_RERUN:
        with pytest.raises(uav_erg.UavErgError, match="--features rerun"):
            uav_erg.fly(s, plant="ideal", rerun=rrd)
        assert not rrd.exists()
        return
    f = uav_erg.fly(s, plant="ideal", rerun=rrd)
    assert Path(f["rerun"]) == rrd and _rerun("rrd", "verify", str(rrd)).returncode == 0
    chunks = list(RrdReader(rrd).stream())
    _, pos = _series(chunks, "/plots/position", "Scalars:scalars")
    p = np.column_stack([f["trajectory"][c] for c in ("p_x", "p_y", "p_z")])
    np.testing.assert_allclose(pos, p, atol=1e-9, rtol=0)
