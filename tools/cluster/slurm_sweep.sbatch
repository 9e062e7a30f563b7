#!/usr/bin/env bash
# Slurm array job: one `testbed sweep` split into SLURM_ARRAY_TASK_COUNT shards of its grid
# points (--shard i/n), all into one sweep folder OUT on a shared filesystem; then a
# dependent one-task job (MODE=finish) runs the same sweep unsharded: every point already
# done is kept, the points of a failed or cancelled shard are computed there, and it
# writes the table (sweep.json), the breaking points and the report. See
# tools/cluster/README.md.
#
#   args="--preset P --detector D --vary detector.k=1:5:1 --scenes 50 --seed 3"
#   jid=$(sbatch --parsable --array=0-7 --output=/shared/sw/logs/%x_%A_%a.log \
#         --export=ALL,SWEEP_ARGS="$args",OUT=/shared/sw,DB=postgresql://me@dbhost/studies \
#         tools/cluster/slurm_sweep.sbatch)
#   sbatch --dependency=afterany:$jid --array=0 --output=/shared/sw/logs/%x_%A.log \
#         --export=ALL,MODE=finish,SWEEP_ARGS="$args",OUT=/shared/sw,DB=postgresql://me@dbhost/studies \
#         tools/cluster/slurm_sweep.sbatch
#
# Every point is recorded as a run in the experiment database DB: with tasks on several
# nodes it must be a postgresql:// URL (an SQLite file is for one machine); an SQLite file
# is refused inside a job unless ALLOW_SQLITE=1 (a one-node cluster). Resume: submit the
# two again; done points are kept.
#
#SBATCH --job-name=testbed-sweep
#SBATCH --array=0-7
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=04:00:00
#SBATCH --requeue
set -euo pipefail

SWEEP_ARGS="${SWEEP_ARGS:-}"                  # the sweep's flags (never --out, --shard, --db, --threads)
OUT="${OUT:-}"                                # the sweep folder (shared filesystem)
DB="${DB:-${TESTBED_DB:-}}"                   # experiment database: postgresql:// URL (or a file, one node)
MODE="${MODE:-shard}"                         # shard (array task) | finish
TESTBED="${TESTBED:-${SLURM_SUBMIT_DIR:-$PWD}/build/bin/testbed}"

die() { echo "slurm_sweep: $*" >&2; exit 2; }
[ -x "$TESTBED" ] || die "testbed binary not found: $TESTBED (set TESTBED=...)"
[ -n "$SWEEP_ARGS" ] || die "SWEEP_ARGS is not set (the sweep's --preset --detector --vary ... flags)"
[ -n "$OUT" ] || die "OUT is not set (the sweep folder, on a filesystem every node sees)"
[ -n "$DB" ] || DB="$(dirname "$OUT")/experiments.sqlite"
case "$DB" in
  postgresql://*|postgres://*) ;;
  *)
    if [ "${ALLOW_SQLITE:-0}" != 1 ] && [ -n "${SLURM_JOB_ID:-}" ]; then
      die "DB $DB is an SQLite file: for one machine only; the array's tasks may run on several nodes. Use a postgresql:// URL, or ALLOW_SQLITE=1 on a one-node cluster"
    fi
    ;;
esac
# shellcheck disable=SC2206  # SWEEP_ARGS is a word list on purpose
args=(sweep $SWEEP_ARGS --out "$OUT" --db "$DB" --threads "${SLURM_CPUS_PER_TASK:-1}")
if [ "$MODE" = shard ]; then
  : "${SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch --array=0-N}"
  n="${SHARDS:-${SLURM_ARRAY_TASK_COUNT:?not an array task}}"
  args+=(--shard "$SLURM_ARRAY_TASK_ID/$n" --no-report)
elif [ "$MODE" != finish ]; then
  die "MODE: shard or finish, got '$MODE'"
fi
shown="$(sed 's#://\([^:@/]*\):[^@]*@#://\1:***@#' <<< "${args[*]}")"  # no password in the log
echo "slurm_sweep: $MODE ${SLURM_ARRAY_TASK_ID:-} on $(hostname): $TESTBED $shown"
if command -v srun >/dev/null 2>&1 && [ -n "${SLURM_JOB_ID:-}" ]; then
  exec srun --ntasks=1 "$TESTBED" "${args[@]}"
fi
exec "$TESTBED" "${args[@]}"
