#!/usr/bin/env bash
# One-line Slurm submission of a sharded `testbed generate` (tools/cluster/slurm_generate.sbatch):
# the array job of the shards that are not finished yet and the dependent merge.
#
#   tools/cluster/submit_slurm.sh --shards N --out DIR [options] -- --preset P --scenes S --seed K [--sensor X] [FLAGS...]
#
# What it takes care of (each a way a plain sbatch went wrong on a real cluster):
#   * Task size from the cluster (sinfo): --cpus-per-task defaults to the cluster's CPUs
#     shared by the shards, at most the smallest node's CPUs (a task larger than every
#     node stays PENDING forever with Reason=PartitionConfig and no error; a request like
#     that is refused here); --mem to a share of the smallest node's memory, at most 8 GB.
#   * Logs beside the output: DIR.shards/logs/generate_JOB_TASK.log and merge_JOB.log
#     (absolute --output; never the submit folder).
#   * A failed or cancelled task: the merge depends on the array with afterany (it runs
#     once every task has ended, whatever their state: never PENDING forever with
#     DependencyNeverSatisfied) and checks that every shard finished; if not it fails,
#     naming the shards. Resume: run the SAME command again: finished shards are found on
#     disk (generate_I_of_N.json) and only the others are submitted (SHARDS=N keeps the
#     shard numbering), then a new merge. `scontrol requeue` of a task is not needed.
#
# Options:
#   --shards N          number of shards (array tasks)                         (required)
#   --out DIR           merged dataset, on a filesystem every node sees        (required)
#   --shard-dir DIR     shard folders and logs (default: OUT.shards)
#   --cpus-per-task C   default: sized from sinfo (above)
#   --mem MB            memory per shard task in MB (default: sized from sinfo)
#   --time T            time limit per task (default 04:00:00)
#   --partition P       (default: the cluster's default partition)
#   --max-running M     at most M tasks at once (--array=...%M)
#   --testbed PATH      testbed binary (default: $TESTBED, `testbed` on PATH, else this
#                       checkout's build/bin/testbed)
#   --wait              block until the merge ends; exit with its exit code
# Prints the job ids and the log folder; the last line is JSON
# {"array_job", "tasks", "merge_job", "logs", "cpus_per_task", "mem_mb"}.
set -euo pipefail

die() { echo "submit_slurm: $*" >&2; exit 2; }
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
shards="" out="" shard_dir="" cpus="" mem="" time_limit="04:00:00" partition="" max_running="" testbed="" wait=0
while [ $# -gt 0 ]; do
  case "$1" in
    --shards) shards="${2:-}"; shift 2 ;;
    --out) out="${2:-}"; shift 2 ;;
    --shard-dir) shard_dir="${2:-}"; shift 2 ;;
    --cpus-per-task) cpus="${2:-}"; shift 2 ;;
    --mem) mem="${2:-}"; shift 2 ;;
    --time) time_limit="${2:-}"; shift 2 ;;
    --partition) partition="${2:-}"; shift 2 ;;
    --max-running) max_running="${2:-}"; shift 2 ;;
    --testbed) testbed="${2:-}"; shift 2 ;;
    --wait) wait=1; shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
    --) shift; break ;;
    *) die "unknown option '$1' (generate flags go after --; see --help)" ;;
  esac
done
[[ "$shards" =~ ^[1-9][0-9]*$ ]] || die "--shards N: need a positive integer, got '$shards'"
[ -n "$out" ] || die "--out DIR is required"
command -v sbatch >/dev/null 2>&1 || die "sbatch not found (not a Slurm submit host?)"

# The generate flags: preset, scenes, seed and sensor go to the script's variables, the
# rest to EXTRA_ARGS.
preset="" scenes="" seed="" sensor="" extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --preset) preset="${2:-}"; shift 2 ;;
    --scenes) scenes="${2:-}"; shift 2 ;;
    --seed) seed="${2:-}"; shift 2 ;;
    --sensor) sensor="${2:-}"; shift 2 ;;
    --out|--out=*|--shard|--shard=*|--threads|--threads=*) die "'$1' is set by the script; do not pass it" ;;
    *) extra+=("$1"); shift ;;
  esac
done
[ -n "$preset" ] && [ -n "$scenes" ] && [ -n "$seed" ] || die "after --: --preset P --scenes S --seed K are required"
# A preset or sensor given as a file is passed by its absolute path (tasks start elsewhere).
[ -f "$preset" ] && preset="$(cd "$(dirname "$preset")" && pwd)/$(basename "$preset")"
[ -n "$sensor" ] && [ -f "$sensor" ] && sensor="$(cd "$(dirname "$sensor")" && pwd)/$(basename "$sensor")"

mkdir -p "$(dirname "$out")"
out="$(cd "$(dirname "$out")" && pwd)/$(basename "$out")"
shard_dir="${shard_dir:-${out%/}.shards}"
mkdir -p "$shard_dir/logs"
shard_dir="$(cd "$shard_dir" && pwd)"
logs="$shard_dir/logs"

if [ -z "$testbed" ]; then
  if [ -n "${TESTBED:-}" ]; then testbed="$TESTBED"
  elif command -v testbed >/dev/null 2>&1; then testbed="$(command -v testbed)"
  else testbed="$(cd "$here/../.." && pwd)/build/bin/testbed"
  fi
fi
[ -x "$testbed" ] || die "testbed binary not found or not executable: $testbed (use --testbed)"
testbed="$(cd "$(dirname "$testbed")" && pwd)/$(basename "$testbed")"

# ------------------------------------------------------------------ size from the cluster
part_args=()
[ -n "$partition" ] && part_args=(--partition "$partition")
nodes="$(sinfo -h -N "${part_args[@]}" -o '%c %m' 2>/dev/null | sort -u)" || true
[ -n "$nodes" ] || die "sinfo lists no nodes${partition:+ in partition $partition} (is slurmctld up? SLURM_CONF?)"
total_cpus=0 min_cpus=0 max_cpus=0 min_mem=0
while read -r c m; do
  c="${c%%[^0-9]*}" m="${m%%[^0-9]*}"
  total_cpus=$((total_cpus + c))
  [ "$min_cpus" -eq 0 ] || [ "$c" -lt "$min_cpus" ] && min_cpus="$c"
  [ "$c" -gt "$max_cpus" ] && max_cpus="$c"
  [ "$min_mem" -eq 0 ] || [ "$m" -lt "$min_mem" ] && min_mem="$m"
done <<< "$nodes"
if [ -z "$cpus" ]; then
  cpus=$(( total_cpus / shards ))
  [ "$cpus" -ge 1 ] || cpus=1
  [ "$cpus" -le "$min_cpus" ] || cpus="$min_cpus"
fi
[[ "$cpus" =~ ^[1-9][0-9]*$ ]] || die "--cpus-per-task: need a positive integer, got '$cpus'"
[ "$cpus" -le "$max_cpus" ] ||
  die "--cpus-per-task $cpus: no node${partition:+ of partition $partition} has that many CPUs (largest: $max_cpus); the tasks would stay PENDING (Reason=PartitionConfig)"
if [ -z "$mem" ]; then
  mem=$(( min_mem * cpus / min_cpus ))
  [ "$mem" -le 8192 ] || mem=8192
  [ "$mem" -ge 1 ] || mem=1
fi
[[ "$mem" =~ ^[1-9][0-9]*$ ]] || die "--mem: megabytes as a positive integer, got '$mem'"

# ------------------------------------------------------------------ what is left to do
todo=()
for ((i = 0; i < shards; i++)); do
  [ -f "$shard_dir/shard_${i}_of_${shards}/generate_${i}_of_${shards}.json" ] || todo+=("$i")
done
export PRESET="$preset" SCENES="$scenes" SEED="$seed" SENSOR="$sensor" OUT="$out" SHARDS_DIR="$shard_dir" \
  SHARDS="$shards" TESTBED="$testbed" EXTRA_ARGS="${extra[*]+"${extra[*]}"}"
array_job="" tasks=""
dep=()
if [ ${#todo[@]} -gt 0 ]; then
  tasks="$(IFS=,; echo "${todo[*]}")"
  spec="$tasks${max_running:+%$max_running}"
  array_job="$(MODE=generate sbatch --parsable --export=ALL "${part_args[@]}" --array="$spec" \
    --cpus-per-task="$cpus" --mem="$mem" --time="$time_limit" --job-name=testbed-generate \
    --output="$logs/generate_%A_%a.log" "$here/slurm_generate.sbatch")"
  array_job="${array_job%%;*}"
  dep=(--dependency="afterany:$array_job")
  echo "submit_slurm: array job $array_job: shards $tasks of $shards (${#todo[@]} to do), $cpus CPUs and $mem MB each"
else
  echo "submit_slurm: all $shards shards finished already; merge only"
fi
merge_args=(--parsable --export=ALL "${part_args[@]}" "${dep[@]+"${dep[@]}"}" --array=0 --cpus-per-task=1
            --mem=$(( mem < 4096 ? mem : 4096 )) --time="$time_limit" --job-name=testbed-merge --output="$logs/merge_%A.log")
echo "submit_slurm: logs in $logs"
rc=0
merge_job="$(MODE=merge sbatch "${merge_args[@]}" "$here/slurm_generate.sbatch")"
merge_job="${merge_job%%;*}"
echo "submit_slurm: merge job $merge_job (afterany: runs when every task has ended; fails naming unfinished shards)"
if [ "$wait" -eq 1 ]; then
  # Polled here (sbatch --wait backs off to 32 s between looks).
  while [ -n "$(squeue -h -j "$merge_job" -o %i 2>/dev/null)" ]; do sleep 0.5; done
  info="$(scontrol show job -o "$merge_job" 2>/dev/null || true)"
  state="$(sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' <<< "$info" | head -1)"
  code="$(sed -n 's/.* ExitCode=\([0-9]*\):.*/\1/p' <<< "$info" | head -1)"
  [ "$state" = COMPLETED ] || rc="${code:-1}"
  [ "$rc" -ne 0 ] || [ "$state" = COMPLETED ] || rc=1
  echo "submit_slurm: merge job $merge_job ${state:-ended} (exit code ${code:-?}); log: $logs/merge_${merge_job}.log"
  [ "$rc" -eq 0 ] || tail -3 "$logs/merge_${merge_job}.log" >&2 2>/dev/null || true
fi
printf '{"array_job": "%s", "tasks": "%s", "merge_job": "%s", "logs": "%s", "cpus_per_task": %d, "mem_mb": %d}\n' \
  "$array_job" "$tasks" "$merge_job" "$logs" "$cpus" "$mem"
exit "$rc"
