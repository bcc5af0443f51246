#!/usr/bin/env bash
# Mutation testing of the safety-relevant core with cargo-mutants (issue 23,
# docs/mutants.md): every mutant of the files below is built and run against the fast
# safety test selection; a mutant that no test notices is "missed".
#
# Usage: bash scripts/mutants.sh [options]
#   --file PATH      mutate only this file (repeatable; default: the safety-relevant core,
#                    FILES below)
#   --shard-size M   about M mutants per shard (default 24); shards are cargo-mutants'
#                    round-robin --shard k/n, each with its own output directory
#   --seed S         the order in which the shards are run (default 1); with --ci, which
#                    shard (default: the number of commits on HEAD, so each commit samples
#                    another one, deterministically)
#   --ci             one seeded shard of ~8 mutants over CI_FILES (the files whose survivors
#                    are all killed or explained; the shard size is 8); exits 1 if a missed
#                    mutant is not listed as equivalent
#   --max-shards K   stop after K shards in this run (a later run resumes)
#   --retest         rerun the finished shards' missed and timed-out mutants by name (after
#                    a new test), into shard-K/retest-TIME; the latest outcome counts
#   --timeout S      test timeout per mutant (default 60 s; the selection takes ~3 s); a
#                    mutant that outlasts it (an endless loop) counts as detected
#   --table          print the table of what has been run, run nothing
#   --fresh          forget this configuration's earlier results
#
# Resumable: the results live in target/mutants/runs/KEY/shard-K/mutants.out, KEY a hash
# of the mutated sources, the file list and the shard count; a rerun with the same
# sources skips the finished shards. The mutants are built and tested in a scratch copy
# of the tree (target/mutants/tree: cargo-mutants --in-place there, never in this tree)
# whose target directory is kept between runs (incremental builds, cargo profile
# `mutants`), one mutant at a time (--in-place is serial: -j 1, a shared two-core machine).
#
# Test selection per mutant (TESTS): tests/safety_logic.rs (the terminal condition and
# the verified-reference fallback by their properties, ~2 s).
#
# Not mutated (EXCLUDE_RE): function-return replacements built from nalgebra
# constructors (Vector3::new(), Matrix2::from(1.0), ...): cargo-mutants does not know
# nalgebra's types, nearly all of them do not compile and the rest panic in the
# constructor.
#
# Exit: 0 when every tested mutant is caught, unviable, timed out (a hang: detected) or
# listed as equivalent
# (scripts/mutants-equivalent.txt), 1 otherwise; 2 on a usage error.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT="$PWD"

FILES=(
  src/erg/trajectory.rs
  src/erg/mod.rs
  src/erg/lyapunov.rs
  src/erg/fast.rs
  src/design/robust.rs
  src/design/inner.rs
  src/design/outer.rs
  src/design/lmi.rs
  src/design/mod.rs
  src/design/certificate.rs
  src/design/certify.rs
  src/design/noise.rs
  src/control.rs
)
# the files --ci samples from: those whose every survivor is killed or listed as
# equivalent (docs/mutants.md), so that a missed mutant in the sample is a new blind spot
CI_FILES=(
  src/erg/trajectory.rs
  src/erg/mod.rs
  src/erg/lyapunov.rs
  src/erg/fast.rs
  src/design/lmi.rs
  src/design/robust.rs
  src/design/mod.rs
  src/design/inner.rs
  src/design/outer.rs
  src/design/certificate.rs
  src/design/certify.rs
  src/design/noise.rs
  src/control.rs
)
TESTS=(--test=safety_logic)
EXCLUDE_RE='with \(?(Vector[23]|UnitQuaternion|Quaternion|Matrix[234])::'
EQUIVALENT="$ROOT/scripts/mutants-equivalent.txt"

files=()
shard_size=24
seed=""
ci=0
max_shards=0
retest=0
timeout=60
table_only=0
fresh=0
while [ $# -gt 0 ]; do
  case "$1" in
    --file) files+=("$2"); shift 2 ;;
    --shard-size) shard_size="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --ci) ci=1; shift ;;
    --max-shards) max_shards="$2"; shift 2 ;;
    --retest) retest=1; shift ;;
    --timeout) timeout="$2"; shift 2 ;;
    --table) table_only=1; shift ;;
    --fresh) fresh=1; shift ;;
    -h|--help) sed -n '2,40p' "$0"; exit 0 ;;
    *) echo "scripts/mutants.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
if [ ${#files[@]} -eq 0 ]; then
  if [ "$ci" = 1 ]; then files=("${CI_FILES[@]}"); else files=("${FILES[@]}"); fi
fi
if [ "$ci" = 1 ]; then
  shard_size=8
  [ -n "$seed" ] || seed="$(git rev-list --count HEAD 2>/dev/null || echo 1)"
fi
[ -n "$seed" ] || seed=1

if ! cargo mutants --version >/dev/null 2>&1; then
  echo "== installing cargo-mutants (cargo install --locked cargo-mutants)"
  cargo install --locked cargo-mutants
fi

file_args=()
for f in "${files[@]}"; do
  [ -f "$f" ] || { echo "scripts/mutants.sh: no such file $f" >&2; exit 2; }
  file_args+=(-f "$f")
done
common=(-p uav-erg "${file_args[@]}" -E "$EXCLUDE_RE")
# the selection goes to the build (cargo test --no-run) as well as to the run: -C, not `--`
test_args=()
for t in "${TESTS[@]}"; do test_args+=(-C "$t"); done

total="$(cargo mutants --list "${common[@]}" | wc -l)"
shards=$(( (total + shard_size - 1) / shard_size ))
[ "$shards" -ge 1 ] || shards=1
key="$( { printf '%s\n' "${files[@]}" "$shards" "$EXCLUDE_RE"; cat "${files[@]}" Cargo.toml; } | sha256sum | cut -c1-12)"
RUN="$ROOT/target/mutants/runs/$key"
[ "$fresh" = 1 ] && rm -rf "$RUN"
mkdir -p "$RUN"
printf '%s\n' "${files[@]}" > "$RUN/files"
echo "$shards" > "$RUN/shards"

# the shards in a seeded order (all of them), or the CI's one
order="$(python3 -c "import random,sys; s=list(range($shards)); random.Random(int(sys.argv[1])).shuffle(s); print(' '.join(map(str,s)))" "$seed")"
[ "$ci" = 1 ] && order="$(( seed % shards ))"

table() {
  python3 "$ROOT/scripts/mutants_table.py" "$RUN" "$EQUIVALENT"
}

if [ "$table_only" = 0 ]; then
# one run at a time: the scratch tree is shared
  mkdir -p "$ROOT/target/mutants"
  exec 9>"$ROOT/target/mutants/lock"
  if ! flock -n 9; then
    echo "scripts/mutants.sh: another run holds target/mutants/lock; waiting for it" >&2
    flock 9
  fi
  
  # the scratch tree: this tree's tracked and untracked-but-not-ignored files; files gone
  # from here are removed there
  TREE="$ROOT/target/mutants/tree"
  mkdir -p "$TREE"
  # copied only where it differs, with a new mtime: cargo rebuilds what changed (a kept
  # mtime can be older than the scratch tree's last build, and cargo would not rebuild)
  STAGE="$ROOT/target/mutants/stage"
  rm -rf "$STAGE" && mkdir -p "$STAGE"
  git ls-files -co --exclude-standard -z | tar --null -T - -cf - | tar -xf - -C "$STAGE"
  ( cd "$STAGE" && find . -type f ) | while read -r f; do
    if ! cmp -s "$STAGE/$f" "$TREE/$f"; then
      mkdir -p "$(dirname "$TREE/$f")"
      cp "$STAGE/$f" "$TREE/$f"
    fi
  done
  ( cd "$TREE" && find src tests -type f ) | sort > "$TREE/.scratch-files"
  ( git ls-files -co --exclude-standard -- src tests ) | sort > "$TREE/.tree-files"
  comm -23 "$TREE/.scratch-files" "$TREE/.tree-files" | while read -r f; do rm -f "$TREE/$f"; done
  # a run stopped mid-mutant can leave the mutant's code behind in the incremental
  # caches (seen: a test binary still running a restored mutant); after such a stop
  # the workspace's incremental caches are dropped and its sources rebuilt
  if [ -f "$TREE/.running" ]; then
    echo "== the last run did not finish: rebuilding the scratch tree's workspace crates"
    rm -rf "$TREE/target/mutants/incremental"
    find "$TREE/src" "$TREE/tests" -type f -exec touch {} +
  fi
  touch "$TREE/.running"
  echo "== $total mutants in ${#files[@]} files, $shards shards of ~$shard_size, seed $seed (run $key)"
  echo "== baseline: the test selection on the unmutated scratch tree"
  t0=$(date +%s)
  ( cd "$TREE" && cargo test --profile mutants -p uav-erg "${TESTS[@]}" ) > "$RUN/baseline.log" 2>&1 \
    || { tail -30 "$RUN/baseline.log"; echo "scripts/mutants.sh: the tests fail without a mutation" >&2; exit 1; }
  echo "   $(( $(date +%s) - t0 )) s (build and test)"
  ran=0
  for k in $order; do
    out="$RUN/shard-$k"
    if [ -f "$out/done" ]; then
      [ "$retest" = 1 ] || continue
      # the shard's survivors so far, retested by name (a test added since may kill them)
      re="$(python3 "$ROOT/scripts/mutants_table.py" --survivors-re "$out")"
      [ -n "$re" ] || continue
      dir="$out/retest-$(date -u +%Y%m%dT%H%M%S)"
      echo "== shard $k/$shards: retesting its survivors $(date -u +%H:%M:%S)"
      set +e
      ( cd "$TREE" && cargo mutants "${common[@]}" --in-place --baseline skip -F "$re" \
          --profile mutants --timeout "$timeout" --build-timeout 1200 --colors never \
          "${test_args[@]}" --output "$dir" ) > "$dir.log" 2>&1
      rc=$?
      set -e
      case "$rc" in
        0|2|3) ;;
        *) tail -20 "$dir.log"; echo "scripts/mutants.sh: cargo mutants exited $rc retesting shard $k" >&2; exit 1 ;;
      esac
      continue
    fi
    if [ "$max_shards" -gt 0 ] && [ "$ran" -ge "$max_shards" ]; then
      echo "== stopped after $ran shards (--max-shards); rerun to resume"
      break
    fi
    mkdir -p "$out"
    echo "== shard $k/$shards $(date -u +%H:%M:%S)"
    t0=$(date +%s)
    set +e
    ( cd "$TREE" && cargo mutants "${common[@]}" --in-place --baseline skip \
        --shard "$k/$shards" --sharding round-robin --profile mutants \
        --timeout "$timeout" --build-timeout 1200 --colors never \
        "${test_args[@]}" --output "$out" ) > "$out/log" 2>&1
    rc=$?
    set -e
    # 0 all caught, 2 missed, 3 timeouts: the shard ran to its end
    case "$rc" in
      0|2|3) echo "$(( $(date +%s) - t0 ))" > "$out/done" ;;
      *) tail -20 "$out/log"; echo "scripts/mutants.sh: cargo mutants exited $rc on shard $k" >&2; exit 1 ;;
    esac
    ran=$(( ran + 1 ))
  done
  rm -f "$TREE/.running"
  # the scratch tree must be back to the source (cargo-mutants restores each file)
  if grep -rl "changed by cargo-mutants" "$TREE/src" >/dev/null 2>&1; then
    echo "scripts/mutants.sh: a mutation was left in $TREE/src; removing the scratch sources" >&2
    rm -rf "$TREE/src"
  fi
fi
table
