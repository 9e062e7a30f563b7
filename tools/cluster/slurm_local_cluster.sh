#!/usr/bin/env bash
# A throw-away one-node Slurm cluster on this machine, from Debian's packages (slurm-wlm,
# munge), everything under one folder: a generated slurm.conf with this node's real CPUs
# and memory (`slurmd -C`), its own munge key and socket, state, spool, logs and pid
# files; the daemons (munged, slurmctld, slurmd) on free loopback ports. Used by
# tests/tools/slurm_cluster_test.cc; handy to try the Slurm scripts on a laptop.
#
#   tools/cluster/slurm_local_cluster.sh start DIR   # prints: export SLURM_CONF=DIR/slurm.conf
#   SLURM_CONF=DIR/slurm.conf sbatch ...; squeue; scancel ...
#   tools/cluster/slurm_local_cluster.sh stop DIR    # kills the daemons it started (their pid files)
#
# Needs root (slurmd runs jobs as their submitter) or the daemons fail to start; exit 3
# when the Slurm or munge binaries are missing (apt-get install slurm-wlm munge), 1 when
# the cluster does not come up (the daemons' log tails are printed).
set -euo pipefail

die() { echo "slurm_local_cluster: $*" >&2; exit "${2:-1}"; }
[ $# -eq 2 ] || die "usage: $0 start|stop DIR" 2
cmd="$1" dir="$2"
mkdir -p "$dir"
dir="$(cd "$dir" && pwd)"

# Running and not a zombie (a daemon whose parent is gone may wait a while to be reaped).
alive() {
  local st
  st="$(ps -o stat= -p "$1" 2>/dev/null || true)"
  [ -n "$st" ] && [ "${st#Z}" = "$st" ]
}

stop() {
  for d in slurmd slurmctld munged; do
    if [ -f "$dir/$d.pid" ]; then
      pid="$(cat "$dir/$d.pid")"
      kill "$pid" 2>/dev/null || true
      for _ in $(seq 50); do alive "$pid" || break; sleep 0.1; done
      alive "$pid" && kill -9 "$pid" 2>/dev/null || true
      rm -f "$dir/$d.pid"
    fi
  done
}

if [ "$cmd" = stop ]; then
  stop
  exit 0
fi
[ "$cmd" = start ] || die "usage: $0 start|stop DIR" 2

for b in slurmctld slurmd sbatch munged mungekey; do
  command -v "$b" >/dev/null 2>&1 || [ -x "/usr/sbin/$b" ] || die "$b not installed (apt-get install slurm-wlm munge)" 3
done
export PATH="$PATH:/usr/sbin"
[ "$(id -u)" -eq 0 ] || die "needs root (slurmd starts jobs as their user)" 3

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
host="$(hostname -s)"
mkdir -p "$dir/state" "$dir/spool" "$dir/munge"
chmod 700 "$dir/munge"
# munge: a key of our own, a socket in the folder.
[ -f "$dir/munge/munge.key" ] || mungekey --create --keyfile="$dir/munge/munge.key" >/dev/null 2>&1 ||
  dd if=/dev/urandom of="$dir/munge/munge.key" bs=1 count=1024 status=none
chmod 600 "$dir/munge/munge.key"
munged --force --socket="$dir/munge/munge.socket" --key-file="$dir/munge/munge.key" \
  --log-file="$dir/munged.log" --pid-file="$dir/munged.pid" --seed-file="$dir/munge/munged.seed" ||
  die "munged did not start: $(tail -5 "$dir/munged.log" 2>/dev/null)"

# The node as slurmd sees it: CPUs, sockets, cores, threads, memory.
node="$(slurmd -C | head -1)"
case "$node" in NodeName=*) ;; *) die "slurmd -C printed no node line: $node" ;; esac
cat > "$dir/slurm.conf" <<EOF
ClusterName=testbedlocal
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SwitchType=switch/none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=300
KillWait=5
$node State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$dir/slurm.conf"
slurmctld -i -f "$SLURM_CONF" || die "slurmctld did not start: $(tail -5 "$dir/slurmctld.log" 2>/dev/null)"
slurmd -f "$SLURM_CONF" || die "slurmd did not start: $(tail -5 "$dir/slurmd.log" 2>/dev/null)"
for _ in $(seq 150); do
  state="$(sinfo -h -N -o '%t' 2>/dev/null | head -1 || true)"
  case "$state" in idle|mix|alloc) echo "export SLURM_CONF=$SLURM_CONF"; exit 0 ;; esac
  sleep 0.2
done
echo "slurm_local_cluster: the node did not become idle (state '${state:-?}')" >&2
tail -5 "$dir/slurmctld.log" "$dir/slurmd.log" >&2 || true
stop
exit 1
