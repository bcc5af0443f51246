"""Bad input raises a typed exception whose message is exactly the line the CLI
prints after `uav-erg: error: ` (exit code 2) for the same input."""

from __future__ import annotations

import pytest
import uav_erg

from conftest import PAPER, cli_error

PAPER_TEXT = PAPER.read_text()


def variant(tmp_path, name, old, new):
    assert old in PAPER_TEXT, old
    p = tmp_path / f"{name}.toml"
    p.write_text(PAPER_TEXT.replace(old, new, 1))
    return p


# (name, replaced text, replacement, exception class, CLI command that reports it)
CASES = [
    ("negative_duration", "duration_s = 60.0", "duration_s = -1.0", uav_erg.ParamError, "fly"),
    ("unknown_key", "tolerance_m = 0.1", "tolerance_m = 0.1\nspeed = 3", uav_erg.ScenarioError, "fly"),
    ("bad_toml", "tolerance_m = 0.1", "tolerance_m = = 0.1", uav_erg.ScenarioError, "fly"),
    ("dalpha_too_large", "dalpha_deg = 35.0", "dalpha_deg = 80.0", uav_erg.ParamError, "design"),
    ("plant_step", "erg_step = 0.001", "erg_step = 0.0015", uav_erg.ParamError, "fly"),
    # a sphere whose influence region overlaps the wall's (Theorem 2)
    ("overlap", "center = [0.0, 23.0, 0.0]", "center = [-20.0, -20.0, 0.0]", uav_erg.ParamError, "design"),
]


@pytest.mark.parametrize("name,old,new,exc,cmd", CASES, ids=[c[0] for c in CASES])
def test_scenario_errors_match_cli(tmp_path, name, old, new, exc, cmd):
    path = variant(tmp_path, name, old, new)
    # the Python Design is the rigid body's (plant="ideal"), as `design --plant ideal`
    extra = ["--out", tmp_path / "out", "--no-figures"] if cmd == "fly" else ["--plant", "ideal"]
    expected = cli_error(cmd, path, *extra)
    with pytest.raises(exc) as e:
        uav_erg.Design(uav_erg.Scenario.from_file(path))
    assert str(e.value) == expected
    assert isinstance(e.value, uav_erg.UavErgError)


def test_missing_file_matches_cli(tmp_path):
    path = tmp_path / "nope.toml"
    expected = cli_error("fly", path)
    with pytest.raises(uav_erg.ScenarioError) as e:
        uav_erg.Scenario.from_file(path)
    assert str(e.value) == expected and e.value.field == "scenario"


def test_initial_condition_matches_cli(tmp_path):
    """A start on the wrong side of the wall: `uav-erg fly` refuses with eq. 56's margin;
    so do `fly` and `Governor` from Python."""
    path = variant(tmp_path, "start_behind_wall", "p = [0.0, 0.0, 0.0]", "p = [-70.0, 0.0, 0.0]")
    expected = cli_error("fly", path, "--out", tmp_path / "out", "--no-figures")
    assert "eq. 56" in expected
    s = uav_erg.Scenario.from_file(path)
    with pytest.raises(uav_erg.InitialConditionError) as e:
        uav_erg.fly(s)
    assert str(e.value) == expected
    with pytest.raises(uav_erg.InitialConditionError) as e:
        uav_erg.Governor(uav_erg.Design(s), s.initial_state())
    assert str(e.value) == expected
    assert uav_erg.Design(s).report["initial_condition"]["message"] == expected


def test_python_only_arguments():
    s = uav_erg.Scenario.paper()
    d = uav_erg.Design(s)
    with pytest.raises(uav_erg.ParamError, match=r"invalid `plant` = \"mars\""):
        uav_erg.fly(s, plant="mars")
    with pytest.raises(uav_erg.ParamError) as e:
        uav_erg.Governor(d, [0.0] * 13)  # q = 0 is not a unit quaternion
    assert e.value.field == "state.q" and "unit quaternion" in str(e.value)
    with pytest.raises(uav_erg.ParamError) as e:
        uav_erg.Governor(d, [0.0] * 12)
    assert e.value.field == "state"
    g = uav_erg.Governor(d, s.initial_state())
    with pytest.raises(uav_erg.ParamError) as e:
        g.step(s.initial_state(), [0.0, float("nan"), 0.0], 0.0)
    assert e.value.field == "r"
    with pytest.raises(uav_erg.ParamError):
        uav_erg.campaign(0)
    with pytest.raises(uav_erg.ScenarioError):
        uav_erg.Scenario.from_dict({"name": "x"})
    with pytest.raises(uav_erg.ScenarioError, match="unknown field `speed`"):
        uav_erg.Scenario.from_dict({**s.to_dict(), "speed": 3})


def test_design_report_has_the_guarantee_table_and_strict_refuses_not_covered(tmp_path):
    d = uav_erg.Design(uav_erg.Scenario.paper())
    rows = d.report["guarantees"]
    assert d.report["margins"] == "lyapunov"
    assert {r["constraint"] for r in rows} >= {"thrust", "torque", "attitude", "wall[1]", "sphere[1]"}
    assert all(r["status"] in ("proved", "sampled", "not_covered") for r in rows)
    uav_erg.Design(uav_erg.Scenario.paper(), strict=True)  # nothing not covered
    text = PAPER_TEXT + "\n[wind]\nmean = [3.0, 0.0, 0.0]\n"
    windy = uav_erg.Scenario.from_toml(text)
    assert any(r["status"] == "not_covered" for r in uav_erg.Design(windy).report["guarantees"])
    with pytest.raises(uav_erg.ParamError, match="not covered"):
        uav_erg.Design(windy, strict=True)
