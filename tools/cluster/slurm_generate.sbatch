#!/usr/bin/env bash
# Slurm array job: one `testbed generate` run split into SLURM_ARRAY_TASK_COUNT shards,
# one per array task, each writing its own folder under a shared SHARDS_DIR; a dependent
# one-task job (MODE=merge) merges them into OUT. See tools/cluster/README.md.
#
# Submit with the wrapper (sizes the tasks from the cluster, logs beside the output, a
# merge that runs after every task ended and says which shards to resubmit; rerunning it
# resubmits only the unfinished shards):
#   tools/cluster/submit_slurm.sh --shards 16 --out /shared/ds -- --preset P --scenes 1000 --seed 1
# or by hand (from the repository root, or set TESTBED):
#   jid=$(sbatch --parsable --output=/shared/logs/%x_%A_%a.log tools/cluster/slurm_generate.sbatch)
#   sbatch --dependency=afterany:$jid --array=0 --cpus-per-task=1 --mem=4G \
#          --export=ALL,MODE=merge tools/cluster/slurm_generate.sbatch
# Override the variables below without editing: sbatch --export=ALL,PRESET=shopfloor,SCENES=200 ...
# The shard count is the array size: change --array (0-based, contiguous, e.g. 0-63 or
# 0-63%16 to run at most 16 at a time); the merge job finds the shards itself. With
# SHARDS=N set, the array may be any subset of 0..N-1 (resubmitting some shards).
# Resumable: resubmit the same two commands after a timeout / preemption / node failure;
# finished scenes are skipped and the merge is idempotent.
#
#SBATCH --job-name=testbed-generate
#SBATCH --array=0-15
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=04:00:00
#SBATCH --output=testbed-generate_%A_%a.log
#SBATCH --requeue
set -euo pipefail

# ---------------------------------------------------------------- run parameters
PRESET="${PRESET:-textured_groceries}"
SCENES="${SCENES:-1000}"
SEED="${SEED:-1}"
SENSOR="${SENSOR:-}"                         # empty: the preset's own sensor
OUT="${OUT:-$PWD/datasets/${PRESET}_s${SEED}}"  # merged dataset (shared filesystem)
SHARDS_DIR="${SHARDS_DIR:-${OUT%/}.shards}"   # shard folders (shared filesystem)
EXTRA_ARGS="${EXTRA_ARGS:-}"                 # more generate flags, e.g. "--png-level 3"
TESTBED="${TESTBED:-${SLURM_SUBMIT_DIR:-$PWD}/build/bin/testbed}"
MODE="${MODE:-generate}"                     # generate (array task) | merge
SHARDS="${SHARDS:-}"                         # shard count; empty: the array's task count
# ---------------------------------------------------------------------------------

die() { echo "slurm_generate: $*" >&2; exit 2; }
[ -x "$TESTBED" ] || die "testbed binary not found: $TESTBED (set TESTBED=...)"

if [ "$MODE" = generate ]; then
  : "${SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch --array=0-N}"
  : "${SLURM_ARRAY_TASK_COUNT:?not an array task}"
  i="$SLURM_ARRAY_TASK_ID" n="$SLURM_ARRAY_TASK_COUNT"
  if [ -n "$SHARDS" ]; then
    n="$SHARDS"
    [ "$i" -lt "$n" ] || die "array task $i is not a shard of SHARDS=$n (task ids 0..$((n - 1)))"
  # --shard i/n needs the task ids to be exactly 0..n-1.
  elif [ "${SLURM_ARRAY_TASK_MIN:-0}" != 0 ] || [ "${SLURM_ARRAY_TASK_MAX:-$((n - 1))}" != $((n - 1)) ]; then
    die "--array must be 0..N-1 with step 1 (got min ${SLURM_ARRAY_TASK_MIN:-?} max ${SLURM_ARRAY_TASK_MAX:-?} count $n)"
  fi
  args=(generate --preset "$PRESET" --scenes "$SCENES" --seed "$SEED"
        --threads "${SLURM_CPUS_PER_TASK:-1}" --shard "$i/$n"
        --out "$SHARDS_DIR/shard_${i}_of_${n}")
  [ -n "$SENSOR" ] && args+=(--sensor "$SENSOR")
  # shellcheck disable=SC2206  # EXTRA_ARGS is a word list on purpose
  [ -n "$EXTRA_ARGS" ] && args+=($EXTRA_ARGS)
  mkdir -p "$SHARDS_DIR"
  echo "slurm_generate: task $i/$n on $(hostname): $TESTBED ${args[*]}"
  if command -v srun >/dev/null 2>&1 && [ -n "${SLURM_JOB_ID:-}" ]; then
    exec srun --ntasks=1 "$TESTBED" "${args[@]}"
  fi
  exec "$TESTBED" "${args[@]}"
elif [ "$MODE" = merge ]; then
  shopt -s nullglob
  dirs=("$SHARDS_DIR"/shard_*_of_*/)
  [ ${#dirs[@]} -gt 0 ] || [ -n "$SHARDS" ] || die "no shard folders in $SHARDS_DIR"
  n="${SHARDS:-}"
  if [ -z "$n" ]; then n="${dirs[0]%/}"; n="${n##*_of_}"; fi
  inputs=() missing=()
  for ((i = 0; i < n; i++)); do
    d="$SHARDS_DIR/shard_${i}_of_${n}"
    [ -f "$d/generate_${i}_of_${n}.json" ] || missing+=("$i")
    inputs+=("$d")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    list="$(IFS=,; echo "${missing[*]}")"
    die "shard(s) $list of $n did not finish (failed, cancelled or still running; see their logs); resubmit them: rerun the same tools/cluster/submit_slurm.sh command (it submits only the unfinished shards), or sbatch --array=$list --export=ALL,SHARDS=$n,... this script, then the merge again"
  fi
  extra=()
  for d in "${dirs[@]}"; do
    case "${d%/}" in *_of_"$n") ;; *) extra+=("${d%/}") ;; esac
  done
  [ ${#extra[@]} -eq 0 ] || die "$SHARDS_DIR holds shard folders of another shard count (${extra[*]}); runs with different shard counts mixed?"
  "$TESTBED" merge "${inputs[@]}" --link --out "$OUT"
  complete=("$OUT"/test/*/scene_gt.json)
  [ ${#complete[@]} -eq "$SCENES" ] || die "$OUT has ${#complete[@]} complete scenes, expected $SCENES"
  echo "slurm_generate: merged $n shards into $OUT ($SCENES scenes)"
else
  die "MODE: generate or merge, got '$MODE'"
fi
