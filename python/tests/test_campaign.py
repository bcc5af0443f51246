"""`uav_erg.campaign` on case ranges is the CLI's campaign, and shards merge exactly."""

from __future__ import annotations

import pytest
import uav_erg

from conftest import run_cli

TIMING = ("wall_clock_s", "cases_per_second", "real_time_factor")


def masked(text: str) -> str:
    """aggregate.json without the values of the three wall-clock lines (each on its own line)."""
    out = []
    for line in text.splitlines(keepends=True):
        key = line.strip().split(":")[0].strip('"')
        out.append(f'  "{key}": <measured>,\n' if key in TIMING else line)
    return "".join(out)


def test_shards_merge_to_the_cli_campaign(tmp_path):
    run_cli("campaign", "--cases", "60", "--seed", "5", "--out", tmp_path / "cli", "--no-progress", "--threads", "2")
    a = uav_erg.campaign(25, seed=5, first_case=0, threads=1)
    b = uav_erg.campaign(35, seed=5, first_case=25, threads=2)
    assert [c["case"] for c in b.cases] == list(range(25, 60))
    assert b.cases[0]["seed"] == uav_erg.case_seed(5, 25)
    m = uav_erg.Campaign.merge([b.jsonl(), a.jsonl()], 5, threads=2)
    m.write(tmp_path / "py")
    assert (tmp_path / "py" / "cases.jsonl").read_bytes() == (tmp_path / "cli" / "cases.jsonl").read_bytes()
    cli_agg = (tmp_path / "cli" / "aggregate.json").read_text()
    py_agg = (tmp_path / "py" / "aggregate.json").read_text()
    assert masked(py_agg) == masked(cli_agg)
    assert masked(py_agg) != py_agg  # the three timing lines were there and masked
    assert m.aggregate["cases"] == 60 and len(m) == 60


def test_merge_refuses_incomplete_or_foreign_shards():
    a = uav_erg.campaign(5, seed=5, first_case=0, threads=1)
    c = uav_erg.campaign(5, seed=5, first_case=10, threads=1)
    with pytest.raises(uav_erg.ParamError, match="case 10 where case 5 was expected"):
        uav_erg.Campaign.merge([a.jsonl(), c.jsonl()], 5)
    with pytest.raises(uav_erg.ParamError, match="not case_seed"):
        uav_erg.Campaign.merge([a.jsonl()], 6)
    with pytest.raises(uav_erg.ParamError, match="case 0 where case 1 was expected|case 1 where case 2"):
        uav_erg.Campaign.merge([a.jsonl(), a.jsonl()], 5)
