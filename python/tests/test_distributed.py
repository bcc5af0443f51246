"""`python -m uav_erg.distributed campaign` on a local 2-CPU Ray writes the same
cases.jsonl (byte for byte) and aggregate.json (byte for byte but the three
wall-clock values) as `uav-erg campaign` with the same seed; the same when a worker
process is killed (SIGKILL) while it runs a shard: Ray re-runs the task."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import REPO, run_cli
from test_campaign import masked

CASES, SEED = 1000, 2026


@pytest.fixture(scope="module")
def cli_campaign(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("cli-campaign")
    run_cli("campaign", "--cases", str(CASES), "--seed", str(SEED), "--out", out, "--no-progress")
    return out


def ray_campaign(out: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "uav_erg.distributed", "campaign", "--cases", str(CASES), "--seed", str(SEED),
           "--out", str(out), "--num-cpus", "2", *extra]
    return subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def assert_same(cli: Path, ray: Path) -> None:
    assert (ray / "cases.jsonl").read_bytes() == (cli / "cases.jsonl").read_bytes()
    a, b = (cli / "aggregate.json").read_text(), (ray / "aggregate.json").read_text()
    assert masked(b) == masked(a)
    assert '"cases": 1000,' in b and '"threads": 2,' in b


def test_ray_campaign_identical_to_cli(cli_campaign, tmp_path):
    p = ray_campaign(tmp_path)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert "1000/1000 cases" in err  # progress was shown
    assert_same(cli_campaign, tmp_path)


def shard_workers() -> list[int]:
    """PIDs of Ray worker processes that are running a shard now (Ray titles a busy
    worker `ray::<task>`, an idle one `ray::IDLE`)."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / "cmdline").read_bytes()
        except OSError:
            continue
        if cmd.startswith(b"ray::_shard"):
            pids.append(int(d.name))
    return pids


def test_ray_campaign_survives_a_killed_worker(cli_campaign, tmp_path):
    # 4 shards of 250 cases (~2-4 s each on one core): the kill lands mid-shard
    p = ray_campaign(tmp_path, "--shard-size", "250", "--max-retries", "3")
    killed = None
    deadline = time.monotonic() + 120
    while killed is None and time.monotonic() < deadline and p.poll() is None:
        busy = shard_workers()
        if busy:
            time.sleep(0.3)  # well inside the shard
            if busy[0] in shard_workers():
                os.kill(busy[0], signal.SIGKILL)
                killed = busy[0]
        time.sleep(0.05)
    assert killed is not None, "no busy shard worker was found to kill"
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert not Path(f"/proc/{killed}").exists()  # the worker really died
    assert_same(cli_campaign, tmp_path)


ROBUSTNESS = REPO / "scenarios" / "robustness.toml"


def test_ray_robustness_identical_to_cli(tmp_path):
    """`python -m uav_erg.distributed robustness` (one task per class and case range, on a
    local 2-CPU Ray) writes the robustness.json of `uav-erg campaign --robustness`, but
    wall_clock_s (every class, one case each: 18 tasks); a shard missing from the merge is
    an error, not a smaller report."""
    import json

    import uav_erg

    cli, ray = tmp_path / "cli", tmp_path / "ray"
    run_cli("campaign", "--plant", "quadrotor", "--robustness", ROBUSTNESS, "--cases", "1", "--seed", "3",
            "--out", cli, "--no-progress")
    cmd = [sys.executable, "-m", "uav_erg.distributed", "robustness", str(ROBUSTNESS), "--cases", "1",
           "--seed", "3", "--out", str(ray), "--num-cpus", "2", "--shard-size", "1"]
    p = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "shards" in p.stderr  # progress was shown
    a, b = (json.loads((d / "robustness.json").read_text()) for d in (cli, ray))
    assert a.pop("wall_clock_s") >= 0 and b.pop("wall_clock_s") >= 0
    assert a == b and len(a["classes"]) >= 10
    assert (ray / "robustness.md").read_text() == (cli / "robustness.md").read_text()
    text = ROBUSTNESS.read_text()
    part = uav_erg.robustness_cases(text, 0, 0, 1, seed=3)
    with pytest.raises(uav_erg.ParamError, match="exactly once"):
        uav_erg.robustness_merge(text, [part], 1, seed=3)


def test_ray_falsify_identical_to_cli(tmp_path):
    """`python -m uav_erg.distributed falsify --shards 2` (two Ray tasks) writes the
    falsify.json of `uav-erg falsify --shards 2`, but for wall_clock_s."""
    import json

    args = ["scenarios/paper.toml", "--budget", "12", "--shards", "2", "--seed", "3"]
    cli = tmp_path / "cli"
    run_cli("falsify", *args, "--out", cli, "--no-progress")
    ray = tmp_path / "ray"
    p = subprocess.run(
        [sys.executable, "-m", "uav_erg.distributed", "falsify", *args, "--out", str(ray), "--num-cpus", "2"],
        cwd=REPO, capture_output=True, text=True, timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert "12 trials in 2 searches" in p.stderr
    a, b = (json.loads((d / "falsify.json").read_text()) for d in (cli, ray))
    for r in (a, b):
        r.pop("wall_clock_s")
    assert a == b
    assert (ray / "falsify.png").stat().st_size > 0
    assert {t["shard"] for t in b["trials"]} == {0, 1}
