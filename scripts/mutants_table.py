"""The table of a scripts/mutants.sh run: per file, mutants, caught, missed, unviable,
timeouts (and those not yet tested), from each shard's mutants.out/outcomes.json; then
the missed mutants, each marked equivalent (with its reason from the equivalents list)
or not.

Usage: python3 scripts/mutants_table.py RUN_DIR EQUIVALENTS_FILE
       python3 scripts/mutants_table.py --survivors-re SHARD_DIR   (the retest's --re)
Exit: 1 if a missed mutant is not listed as equivalent, else 0 (a timed-out mutant, under
which the selection hangs, counts as detected).
"""

import json
import re
import sys
from collections import defaultdict
from pathlib import Path

KINDS = {
    "CaughtMutant": "caught",
    "MissedMutant": "missed",
    "Unviable": "unviable",
    "Timeout": "timeout",
}


def key(name):
    """A mutant's name as cargo-mutants prints it, line and column included: the same
    operator often occurs several times in one function, and only the position tells
    them apart (the equivalents list is refreshed when its files change)."""
    return name.strip()


def mutant_name(m):
    """cargo-mutants' display name of a mutant from mutants.json / outcomes.json."""
    if "name" in m:
        return m["name"]
    span = m.get("span", {}).get("start", {})
    fn = (m.get("function") or {}).get("function_name", "")
    return f"{m['file']}:{span.get('line', 0)}:{span.get('column', 0)}: {m.get('description', '')}" + (
        f" in {fn}" if fn else ""
    )


def load_equivalents(path):
    eq = {}
    p = Path(path)
    if not p.exists():
        return eq
    for line in p.read_text().splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        name, _, reason = line.partition("  # ")
        eq[key(name)] = reason.strip()
    return eq


def outcomes(out):
    """{name: (kind, file)} of one mutants.out directory (the baseline left out)."""
    res = {}
    path = out / "outcomes.json"
    if not path.exists():
        return res
    for o in json.loads(path.read_text()).get("outcomes", []):
        sc = o.get("scenario")
        if not isinstance(sc, dict) or "Mutant" not in sc:
            continue
        m = sc["Mutant"]
        res[mutant_name(m)] = (KINDS.get(o.get("summary"), str(o.get("summary", "other")).lower()), m["file"])
    return res


def shard_outcomes(shard):
    """A shard's outcomes: its run, then each retest of its survivors (the latest wins)."""
    merged = outcomes(shard / "mutants.out")
    for retest in sorted(shard.glob("retest-*")):
        if retest.is_dir():
            merged.update(outcomes(retest / "mutants.out"))
    return merged


def survivors_re(shard):
    """A regex matching exactly the shard's missed and timed-out mutants (empty if none)."""
    names = [n for n, (kind, _) in shard_outcomes(shard).items() if kind in ("missed", "timeout")]
    if not names:
        return ""
    meta = set("\\.+*?()|[]{}^$")
    esc = lambda n: "".join("\\" + ch if ch in meta else ch for ch in n)  # Rust regex syntax
    return "^(" + "|".join(esc(n) for n in sorted(names)) + ")$"


def main():
    if sys.argv[1] == "--survivors-re":
        print(survivors_re(Path(sys.argv[2])))
        return 0
    run, eq_path = Path(sys.argv[1]), sys.argv[2]
    eq = load_equivalents(eq_path)
    files = [f for f in (run / "files").read_text().split()] if (run / "files").exists() else []
    shards = int((run / "shards").read_text()) if (run / "shards").exists() else 0
    counts = defaultdict(lambda: defaultdict(int))
    survivors = []
    done, seconds = 0, 0
    for shard in sorted(run.glob("shard-*"), key=lambda p: int(p.name.split("-")[1])):
        out = shard / "mutants.out"
        planned = []
        if (out / "mutants.json").exists():
            planned = [mutant_name(m) for m in json.loads((out / "mutants.json").read_text())]
        seen = shard_outcomes(shard)
        for name, (kind, file) in seen.items():
            counts[file][kind] += 1
            if kind in ("missed", "timeout"):
                survivors.append((kind, name))
        for name in planned:
            if name not in seen:
                counts[name.split(":")[0]]["untested"] += 1
        if (shard / "done").exists():
            done += 1
            seconds += int((shard / "done").read_text().strip() or 0)
    cols = ["mutants", "caught", "missed", "unviable", "timeout", "untested"]
    print(f"shards finished: {done} of {shards} ({seconds} s)")
    print("| file | " + " | ".join(cols) + " |")
    print("|---|" + "---:|" * len(cols))
    total = defaultdict(int)
    for f in sorted(set(files) | set(counts)):
        c = counts[f]
        n = sum(c[k] for k in cols[1:])
        row = [n] + [c[k] for k in cols[1:]]
        for k, v in zip(cols, row):
            total[k] += v
        print(f"| {f} | " + " | ".join(str(v) for v in row) + " |")
    print("| all | " + " | ".join(str(total[k]) for k in cols) + " |")
    unexplained = 0
    if survivors:
        print("\nsurvivors:")
    for kind, name in sorted(survivors, key=lambda s: s[1]):
        reason = eq.get(key(name))
        if kind == "timeout":
            # a mutant under which the selection never finishes (an endless loop) is
            # detected: the tests do not pass with it (cargo-mutants' reading too);
            # --retest reruns it, in case the machine, not the mutant, was slow
            print(f"  {kind:7} {name}  -- detected: the test selection hangs")
        elif reason is None:
            unexplained += 1
            print(f"  {kind:7} {name}  -- NOT EXPLAINED")
        else:
            print(f"  {kind:7} {name}  -- equivalent: {reason}")
    if unexplained:
        print(f"\n{unexplained} missed mutants not listed in {eq_path}")
    return 1 if unexplained else 0


if __name__ == "__main__":
    sys.exit(main())
