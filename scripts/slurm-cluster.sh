#!/usr/bin/env bash
# A throwaway single-node Slurm cluster in one folder, for the twin's Slurm
# tests and benchmark (needs root and the packages slurmctld, slurmd,
# slurm-client and munge; scripts/deps.sh installs them).
#
#   scripts/slurm-cluster.sh start DIR   # prints `export SLURM_CONF=DIR/slurm.conf`
#   scripts/slurm-cluster.sh stop DIR    # stops the daemons it started (by pid)
#
# Everything lives in DIR: a generated munge key and munged's socket, a
# slurm.conf (proctrack/linuxproc and task/none: no cgroups needed, as in a
# container), the daemons' state, logs and pid files. Nothing outside DIR is
# touched; the daemons are found again by their pid files.
set -euo pipefail

cmd="${1:?usage: slurm-cluster.sh start|stop DIR}"
dir="${2:?usage: slurm-cluster.sh start|stop DIR}"
mkdir -p "$dir"
dir="$(cd "$dir" && pwd)"

stop() {
    for d in slurmd slurmctld munged; do
        f="$dir/$d.pid"
        if [ -s "$f" ]; then
            pid="$(cat "$f")"
            kill "$pid" 2>/dev/null || true
            for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            kill -9 "$pid" 2>/dev/null || true
            rm -f "$f"
        fi
    done
}

case "$cmd" in
stop)
    stop
    exit 0
    ;;
start) ;;
*)
    echo "usage: slurm-cluster.sh start|stop DIR" >&2
    exit 2
    ;;
esac

if [ "$(id -u)" -ne 0 ]; then
    echo "slurm-cluster: needs root (slurmd runs jobs as their users)" >&2
    exit 3
fi
for exe in munged mungekey slurmctld slurmd sbatch squeue scontrol; do
    if ! command -v "$exe" >/dev/null && [ ! -x "/usr/sbin/$exe" ]; then
        echo "slurm-cluster: $exe not found (install slurmctld slurmd slurm-client munge: scripts/deps.sh)" >&2
        exit 3
    fi
done
export PATH="$PATH:/usr/sbin"

mkdir -p "$dir/munge" "$dir/ctld" "$dir/spool" "$dir/log"
chmod 700 "$dir/munge"
# A fresh key: this cluster trusts nothing else.
rm -f "$dir/munge/munge.key"
mungekey --create --keyfile="$dir/munge/munge.key" --bits=1024 >/dev/null 2>&1 ||
    dd if=/dev/urandom of="$dir/munge/munge.key" bs=128 count=1 status=none
chmod 400 "$dir/munge/munge.key"
socket="$dir/munge/munge.socket"
munged --force --key-file="$dir/munge/munge.key" --socket="$socket" \
    --pid-file="$dir/munged.pid" --log-file="$dir/log/munged.log" \
    --seed-file="$dir/munge/seed" 2>>"$dir/log/munged.log"

host="$(hostname -s)"
cpus="$(nproc)"
mem_mb=$(($(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 / 2))
cat >"$dir/slurm.conf" <<EOF
# A single-node cluster for the twin's tests (scripts/slurm-cluster.sh).
ClusterName=twintest
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$((16817 + RANDOM % 1000))
SlurmdPort=$((17818 + RANDOM % 1000))
AuthType=auth/munge
AuthInfo=socket=$socket
CryptoType=crypto/munge
StateSaveLocation=$dir/ctld
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
# No cgroups here: track processes by their parents, bind nothing.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
# Quick turnaround: ended jobs are forgotten after 5 minutes.
MinJobAge=300
SchedulerParameters=sched_interval=1
MaxArraySize=1001
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$host CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=twin Nodes=$host Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
EOF
export SLURM_CONF="$dir/slurm.conf"
# -i: ignore (and clear) any state a previous cluster left in the folder.
slurmctld -i -f "$SLURM_CONF" 2>>"$dir/log/slurmctld.log"
slurmd -f "$SLURM_CONF" 2>>"$dir/log/slurmd.log"

for _ in $(seq 100); do
    if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
        echo "export SLURM_CONF=$SLURM_CONF"
        exit 0
    fi
    sleep 0.2
done
echo "slurm-cluster: the node did not come up within 20 s; sinfo says: $(sinfo -h 2>&1 | head -3)" >&2
echo "--- slurmctld.log" >&2
tail -n 20 "$dir/log/slurmctld.log" >&2 || true
echo "--- slurmd.log" >&2
tail -n 20 "$dir/log/slurmd.log" >&2 || true
stop
exit 4
