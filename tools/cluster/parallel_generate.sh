#!/usr/bin/env bash
# Runs one `testbed generate` as N shards on this machine (GNU parallel, or xargs -P when
# parallel is not installed), then merges the shards into one dataset that is identical to
# the unsharded run (except the generate_*_of_*.json timing summaries).
#
# Usage:
#   tools/cluster/parallel_generate.sh --shards N --out DIR [options] -- GENERATE_FLAGS...
#   e.g. tools/cluster/parallel_generate.sh --shards 4 --out /data/groceries -- \
#          --preset textured_groceries --sensor kinect_v1 --scenes 1000 --seed 7
#
# Options:
#   --shards N        number of shards (required)
#   --out DIR         merged dataset (required); shards go to DIR.shards/shard_I_of_N
#   --jobs J          shards run at the same time (default: N)
#   --shard-dir DIR   where the shard folders and their logs go (default: OUT.shards)
#   --testbed PATH    testbed binary (default: $TESTBED, else `testbed` on PATH, else
#                     build/bin/testbed of this checkout)
#   --copy            merge by copying (default: hard links, falls back to copies)
#   --clean           delete the shard folders after a successful merge
#   --engine E        parallel | xargs (default: parallel if installed, else xargs;
#                     also $PARALLEL_ENGINE)
# GENERATE_FLAGS are passed to every shard (never --out / --shard). Without --threads each
# shard gets max(1, cores / J) threads; the output does not depend on the thread count.
#
# Resumable: after a kill (Ctrl-C, reboot, OOM) run the same command again. Finished scenes
# are skipped, half-written ones (*.partial) are redone, and the merge is idempotent.
set -euo pipefail

die() { echo "parallel_generate: $*" >&2; exit 2; }

shards="" out="" jobs="" shard_dir="" testbed="${TESTBED:-}" link=1 clean=0
engine="${PARALLEL_ENGINE:-}"
while [ $# -gt 0 ]; do
  case "$1" in
    --shards) shards="${2:-}"; shift 2 ;;
    --out) out="${2:-}"; shift 2 ;;
    --jobs) jobs="${2:-}"; shift 2 ;;
    --shard-dir) shard_dir="${2:-}"; shift 2 ;;
    --testbed) testbed="${2:-}"; shift 2 ;;
    --engine) engine="${2:-}"; shift 2 ;;
    --copy) link=0; shift ;;
    --clean) clean=1; shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
    --) shift; break ;;
    *) die "unknown option '$1' (generate flags go after --; see --help)" ;;
  esac
done
gen_args=("$@")

[[ "$shards" =~ ^[1-9][0-9]*$ ]] || die "--shards N: need a positive integer, got '${shards}'"
[ -n "$out" ] || die "--out DIR is required"
jobs="${jobs:-$shards}"
[[ "$jobs" =~ ^[1-9][0-9]*$ ]] || die "--jobs J: need a positive integer, got '${jobs}'"
shard_dir="${shard_dir:-${out%/}.shards}"
has_threads=0
for a in "${gen_args[@]+"${gen_args[@]}"}"; do
  case "$a" in
    --out|--out=*|--shard|--shard=*) die "'$a' is set by this script; do not pass it" ;;
    --threads|--threads=*) has_threads=1 ;;
  esac
done

if [ -z "$testbed" ]; then
  if command -v testbed >/dev/null 2>&1; then
    testbed="$(command -v testbed)"
  else
    testbed="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)/build/bin/testbed"
  fi
fi
[ -x "$testbed" ] || die "testbed binary not found or not executable: $testbed (use --testbed)"

if [ -z "$engine" ]; then
  if command -v parallel >/dev/null 2>&1; then engine="parallel"; else engine="xargs"; fi
fi
case "$engine" in
  parallel) command -v parallel >/dev/null 2>&1 || die "GNU parallel not installed" ;;
  xargs) ;;
  *) die "--engine: parallel or xargs, got '$engine'" ;;
esac

if [ "$has_threads" -eq 0 ]; then
  cores="$(nproc 2>/dev/null || getconf _NPROCESSORS_ONLN 2>/dev/null || echo 1)"
  threads=$(( cores / jobs )); [ "$threads" -ge 1 ] || threads=1
  gen_args+=(--threads "$threads")
fi

mkdir -p "$shard_dir"
# Exported for the per-shard function (arrays cannot be exported: pass them quoted).
export PG_TESTBED="$testbed" PG_SHARD_DIR="$shard_dir" PG_SHARDS="$shards"
PG_GEN_ARGS="$(printf '%q ' "${gen_args[@]}")"
export PG_GEN_ARGS
run_shard() {
  local i="$1"
  local name="shard_${i}_of_${PG_SHARDS}"
  local -a args=()
  eval "args=($PG_GEN_ARGS)"
  if "$PG_TESTBED" generate "${args[@]}" --shard "${i}/${PG_SHARDS}" \
       --out "$PG_SHARD_DIR/$name" >"$PG_SHARD_DIR/$name.log" 2>&1; then
    echo "parallel_generate: shard ${i}/${PG_SHARDS} done: $(grep -m 1 "scenes written" "$PG_SHARD_DIR/$name.log" || tail -n 1 "$PG_SHARD_DIR/$name.log")"
  else
    local rc=$?
    echo "parallel_generate: shard ${i}/${PG_SHARDS} FAILED (exit $rc), log: $PG_SHARD_DIR/$name.log" >&2
    tail -n 5 "$PG_SHARD_DIR/$name.log" >&2 || true
    return 1
  fi
}
export -f run_shard

echo "parallel_generate: $shards shards, $jobs at a time ($engine), shards in $shard_dir"
status=0
if [ "$engine" = parallel ]; then
  seq 0 $((shards - 1)) | parallel --will-cite --halt soon,fail=1 -j "$jobs" run_shard {} || status=$?
else
  # shellcheck disable=SC2016  # $1 expands in the child bash
  seq 0 $((shards - 1)) | xargs -P "$jobs" -I{} bash -c 'run_shard "$1"' _ {} || status=$?
fi
if [ "$status" -ne 0 ]; then
  echo "parallel_generate: some shards failed; fix the cause and rerun the same command" \
       "(finished scenes are kept)" >&2
  exit 1
fi

inputs=()
for ((i = 0; i < shards; i++)); do inputs+=("$shard_dir/shard_${i}_of_${shards}"); done
merge_flags=()
[ "$link" -eq 1 ] && merge_flags+=(--link)
"$testbed" merge "${inputs[@]}" "${merge_flags[@]+"${merge_flags[@]}"}" --out "$out"
if [ "$clean" -eq 1 ]; then
  rm -rf -- "${inputs[@]}"
  for ((i = 0; i < shards; i++)); do rm -f -- "$shard_dir/shard_${i}_of_${shards}.log"; done
  rmdir -- "$shard_dir" 2>/dev/null || true
fi
echo "parallel_generate: merged $shards shards into $out"
