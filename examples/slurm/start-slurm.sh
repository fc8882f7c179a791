#!/usr/bin/env bash
# A one-node Slurm on this machine, without systemd: installs Debian's slurm-wlm and munge
# when they are missing, writes /etc/slurm/slurm.conf for this node (loopback only), starts
# munged, slurmctld and slurmd, and waits until the node is idle. State, logs and pid files
# go to $SLURM_SCRATCH (default /var/tmp/hinged-quad-slurm). stop-slurm.sh ends it.
set -euo pipefail
scratch=${SLURM_SCRATCH:-/var/tmp/hinged-quad-slurm}

if ! command -v slurmctld >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get -o DPkg::Lock::Timeout=300 update -qq >/dev/null
  apt-get -o DPkg::Lock::Timeout=300 install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
fi

install -d -o munge -g munge -m 0755 /run/munge
if [ ! -s /etc/munge/munge.key ]; then
  mungekey --create --force >/dev/null 2>&1 || /usr/sbin/mungekey --create --force
  chown munge:munge /etc/munge/munge.key
fi
if ! pgrep -u munge -x munged >/dev/null 2>&1; then
  runuser -u munge -- /usr/sbin/munged
fi

install -d -o slurm -g slurm "$scratch" "$scratch/state" "$scratch/log"
install -d -o root -g root "$scratch/spool"
node=$(hostname -s)
nodeline=$(slurmd -C | head -n 1)
mkdir -p /etc/slurm
cat > /etc/slurm/slurm.conf <<CONF
ClusterName=hinged-quad
SlurmctldHost=${node}(127.0.0.1)
SlurmUser=slurm
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MailProg=/bin/true
StateSaveLocation=$scratch/state
SlurmdSpoolDir=$scratch/spool
SlurmctldPidFile=$scratch/slurmctld.pid
SlurmdPidFile=$scratch/slurmd.pid
SlurmctldLogFile=$scratch/log/slurmctld.log
SlurmdLogFile=$scratch/log/slurmd.log
${nodeline} NodeAddr=127.0.0.1
PartitionName=main Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF

pgrep -x slurmctld >/dev/null 2>&1 || slurmctld
pgrep -x slurmd >/dev/null 2>&1 || slurmd
for _ in $(seq 1 60); do
  if sinfo -h -o '%T' 2>/dev/null | grep -qx idle; then
    echo "slurm: node $node idle"
    exit 0
  fi
  sleep 1
done
echo "error: the Slurm node did not become idle; logs in $scratch/log" >&2
sinfo >&2 || true
exit 1
