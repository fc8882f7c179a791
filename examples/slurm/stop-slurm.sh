#!/usr/bin/env bash
# Ends the one-node Slurm of start-slurm.sh (controller, node daemon, munge).
set -uo pipefail
scontrol shutdown >/dev/null 2>&1 || true
for _ in $(seq 1 20); do
  pgrep -x slurmctld >/dev/null 2>&1 || pgrep -x slurmd >/dev/null 2>&1 || break
  sleep 0.5
done
runuser -u munge -- /usr/sbin/munged --stop >/dev/null 2>&1 || true
