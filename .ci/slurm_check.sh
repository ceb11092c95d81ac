#!/usr/bin/env bash
# A real single-node Slurm (Debian's slurmctld, slurmd, munge) on this
# machine: submits deploy/slurm/submit.sh's array job and dependent merge
# job for a small study and checks the merged study.json against an
# unsharded one, byte for byte. Loopback only (SlurmctldHost=localhost).
# Usage: .ci/slurm_check.sh QUADTUNE_BINARY
set -euo pipefail
cd "$(dirname "$0")/.."
qt="$(realpath "$1")"
export DEBIAN_FRONTEND=noninteractive
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null || ! command -v sbatch >/dev/null; then
  for attempt in 1 2 3; do
    if apt-get update -qq && apt-get install -y -qq --no-install-recommends slurmctld slurmd slurm-client munge >/dev/null; then
      break
    fi
    echo "apt-get failed (attempt $attempt); retrying" >&2
    sleep 10
  done
fi
dir="$(mktemp -d /tmp/quadtune-slurm.XXXXXX)"
mkdir -p "$dir/state" "$dir/spool"
cat > "$dir/slurm.conf" <<CONF
ClusterName=quadtune-ci
SlurmctldHost=localhost
SlurmctldPort=6817
SlurmdPort=6818
AuthType=auth/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SlurmUser=root
SlurmdUser=root
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=localhost CPUs=$(nproc) State=UNKNOWN
PartitionName=ci Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$dir/slurm.conf"
cleanup() {
  [ -f "$dir/slurmd.pid" ] && kill "$(cat "$dir/slurmd.pid")" 2>/dev/null || true
  [ -f "$dir/slurmctld.pid" ] && kill "$(cat "$dir/slurmctld.pid")" 2>/dev/null || true
  sleep 1
  rm -rf "$dir"
}
trap cleanup EXIT
mkdir -p /etc/munge /run/munge /var/log/munge /var/lib/munge
[ -s /etc/munge/munge.key ] || mungekey -c -k /etc/munge/munge.key
chown -R munge:munge /etc/munge /run/munge /var/log/munge /var/lib/munge
chmod 400 /etc/munge/munge.key
pgrep -x munged >/dev/null || su -s /bin/sh munge -c munged
for _ in $(seq 1 10); do
  munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break
  sleep 1
done
munge -n | unmunge >/dev/null
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 1 30); do
  sinfo -h -o %T 2>/dev/null | grep -q idle && break
  sleep 1
done
sinfo
cat > "$dir/small.toml" <<CONF
[sim]
horizon = 1.0
[payload]
at = 0.5
[pso]
particles = 12
[study]
seeds = 3
flights = 48
CONF
(cd "$dir" && QUADTUNE="$qt" QUADTUNE_DEVICE=cpu bash "$OLDPWD/deploy/slurm/submit.sh" small.toml sharded 3)
for _ in $(seq 1 150); do
  [ -z "$(squeue -h)" ] && break
  sleep 2
done
if [ -n "$(squeue -h)" ]; then
  squeue; echo "slurm check: jobs still queued after 300 s" >&2; exit 1
fi
"$qt" study --config "$dir/small.toml" --out "$dir/whole" --device cpu >/dev/null
for f in study.json study.md study_convergence.png; do
  cmp "$dir/whole/$f" "$dir/sharded/$f" || { cat "$dir"/*.out >&2; echo "slurm check: $f differs" >&2; exit 1; }
done
echo "slurm check: a 3-task array job and its afterok merge job wrote the unsharded study byte for byte"
