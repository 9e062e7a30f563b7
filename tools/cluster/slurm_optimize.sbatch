#!/usr/bin/env bash
# Slurm array job: workers of one `testbed optimize` study (tools/loop/study.h), one per
# array task, all on one experiment database. See tools/cluster/README.md.
#
#   testbed optimize init --study S ... --dir /shared/S --db postgresql://me@dbhost/studies
#   testbed optimize enqueue --study S --grid ... --db postgresql://me@dbhost/studies
#   sbatch --array=0-7 --output=/shared/S/logs/%x_%A_%a.log \
#          --export=ALL,STUDY=S,DB=postgresql://me@dbhost/studies tools/cluster/slurm_optimize.sbatch
#
# Workers on several nodes need a PostgreSQL database (a postgresql:// URL): an SQLite file
# is for one machine (its locks do not hold over a network file system). With an SQLite
# file the script refuses to run unless every task is on the node of the first
# (ALLOW_SQLITE=1 overrides, e.g. a one-node cluster). Each worker claims sets under a lease
# (LEASE_S) that it renews while it runs; a task that is cancelled, preempted or lost
# leaves its set to be claimed again when the lease runs out, by a worker still running
# (an idle worker waits while sets are running) or by any worker submitted later.
# Resume: submit the array again; done sets are never run again.
#
#SBATCH --job-name=testbed-optimize
#SBATCH --array=0-3
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=04:00:00
#SBATCH --requeue
set -euo pipefail

STUDY="${STUDY:-}"                            # the study (testbed optimize init --study)
DB="${DB:-${TESTBED_DB:-}}"                   # postgresql:// URL (or an SQLite file, one node)
LEASE_S="${LEASE_S:-300}"                     # a claim's lease, renewed while the set runs
EXTRA_ARGS="${EXTRA_ARGS:-}"                  # more `optimize work` flags, e.g. "--search --max 50"
TESTBED="${TESTBED:-${SLURM_SUBMIT_DIR:-$PWD}/build/bin/testbed}"

die() { echo "slurm_optimize: $*" >&2; exit 2; }
[ -x "$TESTBED" ] || die "testbed binary not found: $TESTBED (set TESTBED=...)"
[ -n "$STUDY" ] || die "STUDY is not set (sbatch --export=ALL,STUDY=S,DB=postgresql://...)"
[ -n "$DB" ] || die "DB is not set (a postgresql:// URL; or TESTBED_DB)"
case "$DB" in
  postgresql://*|postgres://*) ;;
  *)
    if [ "${ALLOW_SQLITE:-0}" != 1 ] && [ -n "${SLURM_JOB_NODELIST:-}" ]; then
      first="${SLURMD_NODENAME:-$(hostname -s)}"
      # The array's tasks may land on other nodes: SQLite over a network file system corrupts.
      die "DB $DB is an SQLite file: for one machine only; workers of an array may run on several nodes (node $first). Use a postgresql:// URL, or ALLOW_SQLITE=1 on a one-node cluster"
    fi
    ;;
esac
args=(optimize work --study "$STUDY" --db "$DB" --threads "${SLURM_CPUS_PER_TASK:-1}" --lease-s "$LEASE_S")
# shellcheck disable=SC2206  # EXTRA_ARGS is a word list on purpose
[ -n "$EXTRA_ARGS" ] && args+=($EXTRA_ARGS)
shown="$(sed 's#://\([^:@/]*\):[^@]*@#://\1:***@#' <<< "${args[*]}")"  # no password in the log
echo "slurm_optimize: task ${SLURM_ARRAY_TASK_ID:-?} (job ${SLURM_JOB_ID:-?}) on $(hostname): $TESTBED $shown"
if command -v srun >/dev/null 2>&1 && [ -n "${SLURM_JOB_ID:-}" ]; then
  exec srun --ntasks=1 "$TESTBED" "${args[@]}"
fi
exec "$TESTBED" "${args[@]}"
