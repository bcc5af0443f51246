"""`python -m uav_erg.distributed tune` on Ray Tune: a 3-trial search (the first trial
is the scenario's own tuning) prints a complete [erg] fragment no worse than the
baseline; the objective refuses tunings that violate or break Theorem 2."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib

import uav_erg
from uav_erg import tune

from conftest import PAPER, REPO


def test_objective():
    d = uav_erg.Scenario.from_file(PAPER).to_dict()
    base = tune.evaluate(d, d["erg"], validation_cases=5, seed=1)
    assert base["time_to_goal_s"] == uav_erg.fly(uav_erg.Scenario.from_file(PAPER))["summary"]["time_to_goal_s"]
    assert base["score"] == base["time_to_goal_s"] and base["campaign_violations"] == 0
    # zeta = 30 m: the paper's sphere and wall influence regions overlap (Theorem 2)
    bad = tune.evaluate(d, dict(d["erg"], zeta=30.0), validation_cases=5, seed=1)
    assert bad["score"] >= tune.INFEASIBLE and "Theorem 2" in bad["error"]


def test_tune_cli(tmp_path):
    out = tmp_path / "tune.json"
    p = subprocess.run(
        [sys.executable, "-m", "uav_erg.distributed", "tune", str(PAPER), "--trials", "3",
         "--validation-cases", "5", "--num-cpus", "2", "--out", str(out)],
        cwd=REPO, capture_output=True, text=True, timeout=600,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    frag = p.stdout[p.stdout.index("[erg]"):]
    erg = tomllib.loads(frag)["erg"]
    base = uav_erg.Scenario.from_file(PAPER).to_dict()["erg"]
    assert set(erg) == set(base)
    res = json.loads(out.read_text())
    assert res["trials"] == 3
    assert res["best"]["metrics"]["score"] <= res["baseline"]["metrics"]["score"]
    # the printed tuning flies the scenario as reported
    d = uav_erg.Scenario.from_file(PAPER).to_dict()
    d["erg"] = erg
    f = uav_erg.fly(uav_erg.Scenario.from_dict(d))
    assert f["summary"]["time_to_goal_s"] == res["best"]["metrics"]["time_to_goal_s"]
