"""ERG tuning on Ray Tune: ``python -m uav_erg.distributed tune SCENARIO --trials K``.

The paper gives no ERG tuning. This searches ``kappa_w, kappa_theta, kappa_tau,
kappa_t, kappa_wall, kappa_obs`` (log-uniform, 0.2x to 5x the scenario's), ``zeta``
(2 to 12 m), ``delta`` (0.2 to 2 m, so delta < zeta) and ``eta_w`` (0.2 to 3 m), the
other ``[erg]`` keys kept, for the shortest time to goal on SCENARIO (ideal plant),
subject to zero violations of every kind (thrust, torque, wall, sphere, attitude) in
the scenario's flight and in a validation campaign (``--validation-cases`` random
cases of the ``uav-erg campaign`` generator, seed ``--seed``, flown with the trial's
tuning). A trial that violates anything, or does not reach, scores
``1e6 + violations``. The first trial is the scenario's own tuning (the baseline).

Each trial is one Ray Tune trial (random search, ``--trials`` samples); the best
tuning is printed as an ``[erg]`` fragment to paste into the scenario file, with its
time to goal and its validation campaign beside the baseline's.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

import uav_erg

SEARCHED = ("kappa_w", "kappa_theta", "kappa_tau", "kappa_t", "kappa_wall", "kappa_obs", "zeta", "delta", "eta_w")
INFEASIBLE = 1e6


def evaluate(scenario_dict: dict, erg: dict, validation_cases: int, seed: int, threads: int = 1) -> dict:
    """Fly the scenario and the validation campaign with the tuning ``erg`` (a full
    ``[erg]`` table); the metrics and the score (time to goal, or INFEASIBLE + violations)."""
    d = dict(scenario_dict, erg=erg)
    try:
        s = uav_erg.Scenario.from_dict(d)
        f = uav_erg.fly(s, record=False)
    except uav_erg.UavErgError as e:  # e.g. Theorem 2's non-overlap fails for this zeta
        return {"score": INFEASIBLE * 2, "error": str(e)}
    summ = f["summary"]
    c = uav_erg.campaign(validation_cases, seed=seed, threads=threads, erg=erg).aggregate
    v_flight = sum(summ["violations"].values())
    v_campaign = sum(c["violations"].values())
    ttg = summ["time_to_goal_s"]
    feasible = summ["reached"] and v_flight == 0 and v_campaign == 0
    return {
        "score": ttg if feasible else INFEASIBLE + v_flight + v_campaign,
        "time_to_goal_s": ttg,
        "flight_violations": v_flight,
        "campaign_violations": v_campaign,
        "campaign_cases": c["cases"],
        "campaign_reached": c["reached"],
        "campaign_cases_violating": c["cases_violating"],
        "campaign_time_to_goal_p50": c["time_to_goal_s"]["p50"],
        "campaign_min_wall_m": c["worst"]["min_wall_distance_m"],
        "campaign_min_obstacle_m": c["worst"]["min_obstacle_distance_m"],
    }


def _trial(config: dict) -> dict:
    erg = dict(config["base_erg"], **{k: config[k] for k in SEARCHED})
    return evaluate(config["scenario"], erg, config["validation_cases"], config["seed"])


def search_space(base: dict) -> dict:
    from ray import tune

    space = {k: tune.loguniform(base[k] / 5, base[k] * 5) for k in SEARCHED[:6]}
    space.update(zeta=tune.uniform(2.0, 12.0), delta=tune.uniform(0.2, 2.0), eta_w=tune.uniform(0.2, 3.0))
    return space


def run_tune(scenario_path: Path, trials: int, validation_cases: int = 50, seed: int = 1,
             address: str | None = None, num_cpus: int | None = None, storage: Path | None = None) -> dict:
    """Run the search; returns {"best": {erg, metrics}, "baseline": {erg, metrics}, "trials": n}."""
    import ray
    from ray import tune
    from ray.tune.search.basic_variant import BasicVariantGenerator

    s = uav_erg.Scenario.from_file(scenario_path)
    d = s.to_dict()
    base = d["erg"]
    if address:
        ray.init(address=address, logging_level="ERROR")
    else:
        ray.init(num_cpus=num_cpus or os.cpu_count(), include_dashboard=False, logging_level="ERROR")
    try:
        fixed = {"scenario": d, "base_erg": base, "validation_cases": validation_cases, "seed": seed}
        space = dict(search_space(base), **fixed)
        baseline_point = {k: base[k] for k in SEARCHED}
        storage = storage or Path(tempfile.mkdtemp(prefix="uav-erg-tune-"))
        tuner = tune.Tuner(
            _trial,
            param_space=space,
            tune_config=tune.TuneConfig(
                metric="score", mode="min", num_samples=trials,
                search_alg=BasicVariantGenerator(points_to_evaluate=[baseline_point], random_state=seed),
            ),
            run_config=tune.RunConfig(storage_path=str(storage.resolve()), name="erg", verbose=0),
        )
        grid = tuner.fit()
        rows = []
        for r in grid:
            if r.error or r.metrics is None or "score" not in r.metrics:
                continue
            erg = dict(base, **{k: r.config[k] for k in SEARCHED})
            rows.append((r.metrics["score"], erg, {k: v for k, v in r.metrics.items() if k in _METRIC_KEYS}))
    finally:
        ray.shutdown()
    if not rows:
        raise uav_erg.UavErgError("tune: no trial finished")
    rows.sort(key=lambda x: x[0])
    score, erg, metrics = rows[0]
    baseline = next((m for _, e, m in rows if all(e[k] == base[k] for k in SEARCHED)), None)
    return {"best": {"erg": erg, "metrics": metrics}, "baseline": {"erg": base, "metrics": baseline},
            "trials": len(rows)}


_METRIC_KEYS = ("score", "time_to_goal_s", "flight_violations", "campaign_violations", "campaign_cases",
                "campaign_reached", "campaign_cases_violating", "campaign_time_to_goal_p50",
                "campaign_min_wall_m", "campaign_min_obstacle_m", "error")


def toml_fragment(erg: dict) -> str:
    """The tuning as the scenario file's ``[erg]`` table (every key, shortest round-trip numbers)."""
    lines = ["[erg]"]
    for k, v in erg.items():
        # strings (erg.dsm = "lyapunov" | "trajectory") as TOML strings, numbers as floats
        lines.append(f"{k} = {v!r}".replace("'", '"') if isinstance(v, str) else f"{k} = {float(v)!r}")
    return "\n".join(lines) + "\n"


def cli(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="python -m uav_erg.distributed tune",
                                description="Search the ERG tuning on Ray Tune (see uav_erg.tune).")
    p.add_argument("scenario", type=Path, help="scenario file (TOML), e.g. scenarios/paper.toml")
    p.add_argument("--trials", type=int, required=True, help="number of trials (the first is the scenario's tuning)")
    p.add_argument("--validation-cases", type=int, default=50, help="cases of each trial's validation campaign [50]")
    p.add_argument("--seed", type=int, default=1, help="seed of the validation campaign and of the search [1]")
    p.add_argument("--address", default=None, help="Ray cluster to join; default: a local Ray")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray [default: all cores]")
    p.add_argument("--out", type=Path, default=None, help="also write the result as JSON here")
    a = p.parse_args(argv)
    if a.trials < 1 or a.validation_cases < 1:
        raise uav_erg.ParamError(f"invalid `--trials` = {a.trials} / `--validation-cases` = {a.validation_cases}: must be >= 1")
    res = run_tune(a.scenario, a.trials, a.validation_cases, a.seed, a.address, a.num_cpus)
    b, base = res["best"], res["baseline"]
    print(f"# {res['trials']} trials on {a.scenario}; validation campaign: {a.validation_cases} cases, seed {a.seed}")
    if base:
        print(f"# baseline (the scenario's tuning): time to goal {base['metrics'].get('time_to_goal_s')} s, "
              f"violations flight {base['metrics'].get('flight_violations')} campaign {base['metrics'].get('campaign_violations')}")
    m = b["metrics"]
    print(f"# best: time to goal {m.get('time_to_goal_s')} s, violations flight {m.get('flight_violations')} "
          f"campaign {m.get('campaign_violations')} ({m.get('campaign_reached')}/{m.get('campaign_cases')} reached)")
    print(toml_fragment(b["erg"]), end="")
    if a.out:
        a.out.write_text(json.dumps(res, indent=2) + "\n")
    return 0 if m["score"] < INFEASIBLE else 1


if __name__ == "__main__":
    sys.exit(cli(sys.argv[1:]))
