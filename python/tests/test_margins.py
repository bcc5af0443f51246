"""The margin kinds from Python (issue 21 points 4 and 5): `compare` flies every
governor `uav-erg compare --governors` accepts (erg-fast included) as the CLI does, and
the parameter construction gives each margin kind its own default kappas (the core's
`MarginKappas`): omitted kappas take the kind's defaults, given ones win,
`Scenario.with_margins` switches the kind with that kind's tuning."""

from __future__ import annotations

import json

import pytest
import uav_erg

from conftest import PAPER, REPO, cli_error, run_cli

KAPPAS = ("kappa_w", "kappa_theta", "kappa_tau", "kappa_t", "kappa_wall", "kappa_obs",
          "horizon_s", "kappa_terminal")
CLI_GOVERNORS = ["erg-lyapunov", "erg-trajectory", "erg-fast", "mpc", "cbf"]
NO_VIOLATION = {"thrust": 0, "torque": 0, "wall": 0, "obstacle": 0, "attitude": 0}
WALL_CLOCK_KEYS = {"wall_clock_s", "real_time_factor"}


def kappas(s: uav_erg.Scenario) -> dict:
    erg = s.to_dict()["erg"]
    return {k: erg[k] for k in KAPPAS}


def without_kappas(erg: dict, **extra) -> dict:
    return {**{k: v for k, v in erg.items() if k not in KAPPAS}, **extra}


def test_default_kappas_are_the_scenario_files_tunings_of_each_kind():
    lyap, traj = uav_erg.default_kappas("lyapunov"), uav_erg.default_kappas("trajectory")
    assert set(lyap) == set(traj) == set(KAPPAS)
    assert lyap != traj  # the kinds' kappas have different units
    assert kappas(uav_erg.Scenario.paper()) == lyap
    # scenarios/paper_trajectory.toml gives no kappas: the trajectory defaults
    assert kappas(uav_erg.Scenario.from_file(REPO / "scenarios" / "paper_trajectory.toml")) == traj
    with pytest.raises(uav_erg.ParamError, match="quick"):
        uav_erg.default_kappas("quick")


def test_from_dict_without_kappas_takes_the_kinds_defaults_and_given_ones_win():
    d = uav_erg.Scenario.paper().to_dict()
    for dsm in ("lyapunov", "trajectory"):
        d["erg"] = without_kappas(d["erg"], dsm=dsm)
        assert kappas(uav_erg.Scenario.from_dict(d)) == uav_erg.default_kappas(dsm), dsm
    d["erg"] = without_kappas(d["erg"], dsm="trajectory", kappa_w=0.5)
    k = kappas(uav_erg.Scenario.from_dict(d))
    assert k == {**uav_erg.default_kappas("trajectory"), "kappa_w": 0.5}


def test_with_margins_flies_the_paper_faster_with_the_trajectory_kinds():
    paper = uav_erg.Scenario.paper()
    traj = paper.with_margins("trajectory")
    fast = paper.with_margins("trajectory", "verified_jump")
    assert kappas(traj) == kappas(fast) == uav_erg.default_kappas("trajectory")
    assert fast.to_dict()["erg"]["step_rule"] == "verified_jump"
    # a scenario already of that kind keeps its own kappas; back to Lyapunov: its defaults
    tuned = uav_erg.Scenario.from_dict({**traj.to_dict(), "erg": {**traj.to_dict()["erg"], "kappa_w": 7.0}})
    assert kappas(tuned.with_margins("trajectory"))["kappa_w"] == 7.0
    assert kappas(tuned.with_margins("lyapunov")) == uav_erg.default_kappas("lyapunov")
    times = {}
    for name, s in (("lyapunov", paper), ("trajectory", traj), ("verified jump", fast)):
        summary = uav_erg.fly(s, record=False)["summary"]
        assert summary["reached"], (name, summary)
        assert summary["violations"] == NO_VIOLATION, (name, summary)
        times[name] = summary["time_to_goal_s"]
    print(f"time to goal: {times}")
    assert times["verified jump"] <= times["trajectory"] <= times["lyapunov"], times
    with pytest.raises(uav_erg.ParamError, match="step_rule"):
        paper.with_margins("lyapunov", "verified_jump")  # the jump needs trajectory margins
    with pytest.raises(uav_erg.ParamError, match="jumpy"):
        paper.with_margins("trajectory", "jumpy")


def test_campaign_with_an_erg_table_without_kappas_is_the_kinds_tuning():
    erg = uav_erg.Scenario.paper().to_dict()["erg"]
    omitted = uav_erg.campaign(1, erg=without_kappas(erg, dsm="trajectory"))
    given = uav_erg.campaign(1, erg={**without_kappas(erg, dsm="trajectory"),
                                     **uav_erg.default_kappas("trajectory")})
    assert omitted.jsonl() == given.jsonl()
    assert omitted.cases[0]["violations"] == NO_VIOLATION, omitted.cases


def test_compare_accepts_every_governor_of_the_cli():
    assert uav_erg.governor_names() == CLI_GOVERNORS
    d = uav_erg.Scenario.paper().to_dict()
    d["duration_s"] = 2.0
    short = uav_erg.Scenario.from_dict(d)
    rows = uav_erg.compare(short, CLI_GOVERNORS)
    assert [r["kind"] for r in rows] == ["ErgLyapunov", "ErgTrajectory", "ErgFast", "Mpc", "Cbf"]
    for r in rows:
        v = r["summary"]["violations"]
        # the ERG kinds keep every constraint; the CBF filter does not bound the torque
        assert (v if r["kind"] != "Cbf" else {**v, "torque": 0}) == NO_VIOLATION, r
        assert r["summary"]["duration_s"] == 2.0
    # a comma list as the CLI takes it, and the CLI's default rows
    assert [r["kind"] for r in uav_erg.compare(short, "erg-fast, cbf")] == ["ErgFast", "Cbf"]
    assert [r["kind"] for r in uav_erg.compare(short)] == ["ErgLyapunov", "ErgTrajectory", "Mpc"]
    # an unknown name: the CLI's message
    with pytest.raises(uav_erg.UavErgError) as e:
        uav_erg.compare(short, ["erg-fast", "nope"])
    assert str(e.value) == cli_error("compare", PAPER, "--governors", "erg-fast,nope")


def test_compare_erg_fast_flies_the_paper_as_the_cli(tmp_path):
    run_cli("compare", PAPER, "--governors", "erg-fast", "--out", tmp_path)
    cli_rows = json.loads((tmp_path / "compare.json").read_text())
    (row,) = uav_erg.compare(uav_erg.Scenario.paper(), ["erg-fast"])
    strip = lambda s: {k: v for k, v in s.items() if k not in WALL_CLOCK_KEYS}
    assert strip(row["summary"]) == strip(cli_rows[0]["summary"])
    assert row["path_length_m"] == cli_rows[0]["path_length_m"]
    assert row["summary"]["reached"] and row["summary"]["violations"] == NO_VIOLATION
    print(f"erg-fast, paper: time to goal {row['summary']['time_to_goal_s']} s")


def test_cli_fly_of_a_scenario_with_only_the_margin_kind_set(tmp_path):
    # `uav-erg fly` of scenarios/paper.toml with its kappas removed and only
    # erg.dsm = "trajectory" added flies the trajectory defaults: the same flight as
    # Scenario.paper().with_margins("trajectory")
    lines = [l for l in PAPER.read_text().splitlines()
             if l.split("=")[0].strip() not in KAPPAS]
    text = "\n".join(l + ('\ndsm = "trajectory"' if l.strip() == "[erg]" else "") for l in lines)
    path = tmp_path / "only_dsm.toml"
    path.write_text(text + "\n")
    run_cli("fly", path, "--out", tmp_path / "out", "--no-figures")
    cli = json.loads((tmp_path / "out" / "summary.json").read_text())
    py = uav_erg.fly(uav_erg.Scenario.paper().with_margins("trajectory"), record=False)["summary"]
    strip = lambda s: {k: v for k, v in s.items() if k not in WALL_CLOCK_KEYS}
    assert strip(cli) == strip(py)
    assert cli["reached"] and cli["violations"] == NO_VIOLATION
    assert cli["time_to_goal_s"] < uav_erg.fly(uav_erg.Scenario.paper(), record=False)["summary"]["time_to_goal_s"]
