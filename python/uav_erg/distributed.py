"""Campaigns and ERG tuning on Ray.

``python -m uav_erg.distributed campaign --cases N --seed S --out DIR [--address ADDR]
[--plant P] [--threads T] [--no-progress] [--shard-size K] [--max-retries R]``

Shards the case indices ``0..N`` into ranges, one Ray task per range; each task runs
the Rust campaign on its range (:func:`uav_erg.campaign` with ``first_case``: every case
draws from ``case_seed(S, index)``, so a case does not depend on the shard it ran in).
The driver merges the shards' lines exactly (:meth:`uav_erg.Campaign.merge`: read back
bit for bit, sorted, checked complete, folded by the harness's aggregate) and writes
``cases.jsonl`` / ``aggregate.json`` as ``uav-erg campaign --out DIR`` does: the same
bytes, except the three wall-clock fields of aggregate.json (``wall_clock_s``,
``cases_per_second``, ``real_time_factor``), which measure the run. ``threads`` in the
aggregate is the number of Ray CPUs the campaign ran on.

A worker that dies (killed, out of memory, node lost) loses no case: Ray re-runs its
task (``--max-retries``, default 3), and the merge checks that every case is there once.

Without ``--address`` a local Ray is started on this machine (``--num-cpus``, default
all cores); with ``--address`` (e.g. ``auto`` or ``HEAD_IP:6379``) the driver joins a
running cluster, whose nodes must have this package installed.

``python -m uav_erg.distributed robustness FILE.toml --cases N --seed S --out DIR
[--plant quadrotor] ...`` is ``uav-erg campaign --robustness FILE`` on Ray: one task per
(class, case range), each flying its cases without and with the robust margin
(:func:`uav_erg.robustness_cases`, the file sent as its text); the driver merges the
shards (:func:`uav_erg.robustness_merge`: checked complete) and writes
``robustness.json``, ``robustness.md`` and ``robustness.png`` as the CLI does: the same
but ``wall_clock_s``.

``python -m uav_erg.distributed falsify SCENARIO.toml --budget N --shards K --seed S --out DIR
[--plant P] [--space FILE] ...`` is ``uav-erg falsify --shards K`` on Ray: one task per
independent CMA-ES search (:func:`uav_erg.falsify_shard`, the scenario and space sent
as their text); the driver merges them (:func:`uav_erg.falsify_merge`: checked complete)
and writes ``falsify.json`` and ``falsify.png`` as the CLI does (the same but
``wall_clock_s``); exit 1 and the first counterexample printed as a scenario TOML when a
flight violates a row the table calls proved or sampled.

``python -m uav_erg.distributed tune SCENARIO --trials K`` searches the ERG tuning on
Ray Tune (see :func:`tune_main`).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import uav_erg


def _shard(first_case: int, cases: int, seed: int, plant: str, threads: int) -> bytes:
    """One Ray task: cases ``first_case .. first_case + cases`` -> their cases.jsonl bytes."""
    return uav_erg.campaign(cases, seed=seed, first_case=first_case, plant=plant, threads=threads).jsonl()


def shards(cases: int, shard_size: int) -> list[tuple[int, int]]:
    """(first_case, count) ranges covering 0..cases in order."""
    return [(f, min(shard_size, cases - f)) for f in range(0, cases, shard_size)]


def _init_ray(address: str | None, num_cpus: int | None):
    import ray

    if address:
        ray.init(address=address, logging_level="ERROR")
    else:
        ray.init(num_cpus=num_cpus or os.cpu_count(), include_dashboard=False, logging_level="ERROR")
    return ray


def _check(cases: int, threads: int, plant: str) -> None:
    """The driver's arguments, checked before Ray starts (the CLI's rules and messages)."""
    if cases < 1:
        raise uav_erg.ParamError(f"invalid `--cases` = {cases}: must be >= 1")
    if threads < 1:
        raise uav_erg.ParamError(f"invalid `--threads` = {threads}: must be >= 1")
    if plant not in uav_erg.plant_names():
        raise uav_erg.ParamError(f"invalid `--plant` = {plant!r}: must be one of {', '.join(uav_erg.plant_names())}")


def _gather(ray, pending: dict, total: int, unit: str, t0: float, progress: bool) -> dict:
    """Wait for every task of ``pending`` ({ref: (key, n)}) and return {key: result};
    with ``progress``, a line per finished task (its ``n`` counts ``unit`` of ``total``)."""
    results, done, tasks = {}, 0, len(pending)
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            key, n = pending.pop(ref)
            results[key] = ray.get(ref)
            done += n
            if progress:
                el = time.perf_counter() - t0
                rate = done / max(el, 1e-9)
                print(
                    f"  {done}/{total} {unit}, {len(results)}/{tasks} shards "
                    f"({rate:.1f} {unit}/s, {el:.1f} s elapsed, ~{(total - done) / max(rate, 1e-9):.1f} s left)",
                    file=sys.stderr,
                    flush=True,
                )
    return results


def run_campaign(
    cases: int,
    seed: int,
    out: Path,
    plant: str = "ideal",
    threads: int = 1,
    shard_size: int | None = None,
    max_retries: int = 3,
    progress: bool = True,
    address: str | None = None,
    num_cpus: int | None = None,
) -> uav_erg.Campaign:
    """The campaign on Ray (see the module doc); writes ``out`` and returns the merge."""
    _check(cases, threads, plant)
    ray = _init_ray(address, num_cpus)
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        size = shard_size or max(1, min(250, math.ceil(cases / (4 * max(1, cpus // threads)))))
        task = ray.remote(_shard).options(num_cpus=threads, max_retries=max_retries, retry_exceptions=False)
        t0 = time.perf_counter()
        ranges = shards(cases, size)
        pending = {task.remote(f, n, seed, plant, threads): (f, n) for f, n in ranges}
        parts = _gather(ray, pending, cases, "cases", t0, progress)
        wall = time.perf_counter() - t0
    finally:
        ray.shutdown()
    merged = uav_erg.Campaign.merge(
        [parts[f] for f, _ in ranges], seed, plant=plant, threads=cpus, wall_clock_s=wall
    )
    merged.write(out)
    return merged


def _robustness_shard(text: str, cls: int, first: int, n: int, seed: int, plant: str, threads: int) -> bytes:
    """One Ray task: cases ``first .. first + n`` of class ``cls`` -> their JSON lines."""
    return uav_erg.robustness_cases(text, cls, first, n, seed=seed, plant=plant, threads=threads)


def run_robustness(
    file: Path,
    cases: int,
    seed: int,
    out: Path,
    plant: str = "quadrotor",
    threads: int = 1,
    shard_size: int | None = None,
    max_retries: int = 3,
    progress: bool = True,
    address: str | None = None,
    num_cpus: int | None = None,
) -> dict:
    """The robustness campaign of ``file`` on Ray (see the module doc); writes ``out``
    and returns robustness.json as a dict."""
    _check(cases, threads, plant)
    try:
        text = Path(file).read_text()
    except OSError as e:
        raise uav_erg.HarnessIoError(f"{file}: {e.strerror}") from e
    classes = uav_erg.robustness_classes(text)  # checked before Ray starts
    ray = _init_ray(address, num_cpus)
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        tasks = len(classes) * cases
        size = shard_size or max(1, min(50, math.ceil(tasks / (4 * max(1, cpus // threads)) / len(classes))))
        task = ray.remote(_robustness_shard).options(num_cpus=threads, max_retries=max_retries, retry_exceptions=False)
        t0 = time.perf_counter()
        ranges = [(c, f, n) for c in range(len(classes)) for f, n in shards(cases, size)]
        body = ray.put(text)
        pending = {task.remote(body, c, f, n, seed, plant, threads): ((c, f), n) for c, f, n in ranges}
        parts = list(_gather(ray, pending, tasks, "flights x2", t0, progress).values())
        wall = time.perf_counter() - t0
    finally:
        ray.shutdown()
    return uav_erg.robustness_merge(text, parts, cases, seed=seed, plant=plant, wall_clock_s=wall, out=out)


def _falsify_shard(text: str, budget: int, shard: int, shards: int, seed: int, plant: str, space: str | None) -> bytes:
    """One Ray task: search ``shard`` of ``shards`` -> its falsify.json text."""
    return uav_erg.falsify_shard(text, budget, shard=shard, shards=shards, seed=seed, plant=plant, space_text=space)


def run_falsify(
    scenario: Path,
    budget: int,
    shards: int,
    seed: int,
    out: Path,
    plant: str | None = None,
    space: Path | None = None,
    max_retries: int = 3,
    progress: bool = True,
    address: str | None = None,
    num_cpus: int | None = None,
) -> tuple[dict, str | None]:
    """The falsifier of ``scenario`` in ``shards`` Ray tasks (see the module doc); writes
    ``out`` and returns (falsify.json as a dict, the first counterexample's TOML or None)."""

    def read(p: Path) -> str:
        try:
            return Path(p).read_text()
        except OSError as e:
            raise uav_erg.HarnessIoError(f"{p}: {e.strerror}") from e

    text = read(scenario)
    space_text = read(space) if space is not None else None
    # checked before Ray starts: the scenario, the space and the shard count
    parsed = uav_erg.Scenario.from_toml(text)
    if plant is None:
        # as `uav-erg falsify`: the plant the scenario declares (the plant flown is the
        # plant certified)
        plant = "quadrotor" if parsed.to_dict().get("rotors") is not None else "ideal"
    if shards < 1 or budget < 2 * shards:
        raise uav_erg.ParamError(
            f"`--shards` = {shards}: at least 1, and every search needs at least 2 trials (budget >= 2 shards)"
        )
    ray = _init_ray(address, num_cpus)
    try:
        task = ray.remote(_falsify_shard).options(num_cpus=1, max_retries=max_retries, retry_exceptions=False)
        t0 = time.perf_counter()
        pending = {
            task.remote(text, budget, k, shards, seed, plant, space_text): (k, budget // shards) for k in range(shards)
        }
        parts = list(_gather(ray, pending, budget, "trials", t0, progress).values())
        wall = time.perf_counter() - t0
    finally:
        ray.shutdown()
    return uav_erg.falsify_merge(parts, budget, shards, seed=seed, plant=plant, wall_clock_s=wall, out=out)


def _falsify_cli(argv: list[str]) -> int:
    p = argparse.ArgumentParser(
        prog="python -m uav_erg.distributed falsify",
        description="The falsifier (as `uav-erg falsify --shards K`), one Ray task per independent search.",
    )
    p.add_argument("scenario", type=Path, help="scenario file (e.g. scenarios/paper.toml)")
    p.add_argument("--budget", type=int, required=True, help="trials in all")
    p.add_argument("--shards", type=int, default=None, help="independent searches [default: the Ray CPUs, <= budget / 2]")
    p.add_argument("--space", type=Path, default=None, help="space file ([[param]] name, lo, hi)")
    p.add_argument("--plant", default=None,
                   help=f"plant to fly on: {', '.join(uav_erg.plant_names())} [default: the one the scenario declares, "
                        "quadrotor when it has [rotors], else ideal]")
    p.add_argument("--seed", type=int, default=1, help="search seed")
    p.add_argument("--out", type=Path, required=True, help="output directory for falsify.json and falsify.png")
    p.add_argument("--no-progress", action="store_true", help="no progress lines")
    p.add_argument("--address", default=None, help="Ray cluster to join (e.g. auto, HEAD:6379); default: a local Ray")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray [default: all cores]")
    p.add_argument("--max-retries", type=int, default=3, help="Ray retries of a task whose worker died [default: 3]")
    a = p.parse_args(argv)
    shards = a.shards or max(1, min(a.num_cpus or os.cpu_count() or 1, a.budget // 2))
    report, counterexample = run_falsify(
        a.scenario, a.budget, shards, a.seed, a.out, plant=a.plant, space=a.space,
        max_retries=a.max_retries, progress=not a.no_progress, address=a.address, num_cpus=a.num_cpus,
    )
    print(
        f"falsify {report['scenario']} ({report['plant']}): {len(report['trials'])} trials in {shards} searches, "
        f"{report['refused_count']} refused, {report['counterexamples_count']} counterexamples -> {a.out}",
        file=sys.stderr,
    )
    if counterexample is not None:
        print(counterexample, end="")
        return 1
    return 0


def _ray_arguments(p: argparse.ArgumentParser, plant: str, outputs: str, max_shard: int) -> None:
    """The options both drivers share (those of `uav-erg campaign` and Ray's)."""
    p.add_argument("--plant", default=plant, help=f"plant to fly on: {', '.join(uav_erg.plant_names())}")
    p.add_argument("--seed", type=int, default=1, help="campaign seed (each case derives its own)")
    p.add_argument("--threads", type=int, default=1, help="threads (and Ray CPUs) per task [default: 1]")
    p.add_argument("--out", type=Path, required=True, help=f"output directory for {outputs}")
    p.add_argument("--no-progress", action="store_true", help="no progress lines")
    p.add_argument("--address", default=None, help="Ray cluster to join (e.g. auto, HEAD:6379); default: a local Ray")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray [default: all cores]")
    p.add_argument(
        "--shard-size", type=int, default=None, help=f"cases per Ray task [default: ~4 tasks per CPU, <= {max_shard}]"
    )
    p.add_argument("--max-retries", type=int, default=3, help="Ray retries of a task whose worker died [default: 3]")


def _robustness_cli(argv: list[str]) -> int:
    p = argparse.ArgumentParser(
        prog="python -m uav_erg.distributed robustness",
        description="The robustness campaign (as `uav-erg campaign --robustness FILE`) sharded over Ray tasks.",
    )
    p.add_argument("file", type=Path, help="robustness file (e.g. scenarios/robustness.toml)")
    p.add_argument("--cases", type=int, required=True, help="random geometries per class")
    _ray_arguments(p, "quadrotor", "robustness.json/.md/.png", 50)
    a = p.parse_args(argv)
    run_robustness(
        a.file, a.cases, a.seed, a.out, plant=a.plant, threads=a.threads, shard_size=a.shard_size,
        max_retries=a.max_retries, progress=not a.no_progress, address=a.address, num_cpus=a.num_cpus,
    )
    print((a.out / "robustness.md").read_text(), end="")
    print(f"-> {a.out / 'robustness.json'}")
    return 0


def _campaign_cli(argv: list[str]) -> int:
    p = argparse.ArgumentParser(
        prog="python -m uav_erg.distributed campaign",
        description="Monte-Carlo safety campaign (as `uav-erg campaign`) sharded over Ray tasks.",
    )
    p.add_argument("--cases", type=int, required=True, help="number of random cases")
    _ray_arguments(p, "ideal", "cases.jsonl and aggregate.json", 250)
    a = p.parse_args(argv)
    c = run_campaign(
        a.cases, a.seed, a.out, plant=a.plant, threads=a.threads, shard_size=a.shard_size,
        max_retries=a.max_retries, progress=not a.no_progress, address=a.address, num_cpus=a.num_cpus,
    )
    print((a.out / "aggregate.json").read_text(), end="")
    print(f"-> {a.out}")
    assert len(c) == a.cases
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    cmds = {"campaign": _campaign_cli, "robustness": _robustness_cli, "falsify": _falsify_cli}
    try:
        from . import tune as _tune  # noqa: F401

        cmds["tune"] = _tune.cli
    except ImportError:
        pass
    if not argv or argv[0] not in cmds:
        print(f"usage: python -m uav_erg.distributed {{{','.join(cmds)}}} ...", file=sys.stderr)
        return 2
    try:
        return cmds[argv[0]](argv[1:])
    except uav_erg.UavErgError as e:
        print(f"uav_erg.distributed: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
