#!/usr/bin/env bash
# Start a real single-node Slurm (slurmctld + slurmd + munge) on this machine, for the
# Slurm tests (tests/cli/slurm.rs) and for trying `rollsweep slurm --submit` by hand.
#
#   scripts/slurm-up.sh     # installs the Debian packages if missing, writes
#                           # /etc/slurm/slurm.conf, starts the daemons, waits for `idle`
#   scripts/slurm-down.sh   # stops them again (by their pid files)
#
# Needs root, Debian's slurm 22.05 packages (installed with apt-get when missing, unless
# ROLLSWEEP_SLURM_NO_INSTALL=1) and no init system (daemons run in the background).
# Takes about 10 s when the packages are present.
#
# Exit codes (distinct, so CI can tell "cannot run here" from "broken"):
#   0   Slurm is up: `sinfo` shows node localhost idle, partition debug
#   10  cannot run here: not root, no apt-get to install with, a foreign slurm.conf
#   11  the packages could not be installed
#   12  the daemons did not come up (their logs are printed)
set -euo pipefail

CONF=/etc/slurm/slurm.conf
MARK="# Written by rollsweep scripts/slurm-up.sh (single-node test Slurm)."
LOGS=/var/log/slurm
STATE=/var/lib/slurm

cannot() { echo "slurm-up: CANNOT RUN HERE: $*" >&2; exit 10; }
broken() { echo "slurm-up: FAILED: $*" >&2; exit "${2:-12}"; }

[[ $(id -u) == 0 ]] || cannot "needs root (it installs packages, writes $CONF and starts daemons)"

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
    || ! command -v sinfo >/dev/null || ! command -v munged >/dev/null; then
    [[ ${ROLLSWEEP_SLURM_NO_INSTALL:-0} != 1 ]] || cannot "Slurm is not installed and ROLLSWEEP_SLURM_NO_INSTALL=1"
    command -v apt-get >/dev/null || cannot "Slurm is not installed and there is no apt-get"
    echo "slurm-up: installing slurmctld slurmd slurm-client munge" >&2
    export DEBIAN_FRONTEND=noninteractive
    { apt-get update -qq && apt-get install -y -qq --no-install-recommends \
        slurmctld slurmd slurm-client munge; } >/tmp/slurm-up-apt.log 2>&1 \
        || { tail -20 /tmp/slurm-up-apt.log >&2; broken "apt-get install failed (log above)" 11; }
fi
PATH=/usr/sbin:/usr/bin:$PATH

# Refuse to overwrite a real site configuration.
if [[ -f $CONF ]] && ! grep -qxF "$MARK" "$CONF"; then
    cannot "$CONF exists and was not written by this script; not touching a real Slurm"
fi

# The node's size must not exceed the machine, or slurmd drains it ("Low RealMemory").
CPUS=$(nproc)
MEM_MB=$(awk '/^MemTotal:/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)
(( MEM_MB > 20000 )) && MEM_MB=20000

install -d -m 0755 /etc/slurm "$LOGS" "$STATE/slurmctld" "$STATE/slurmd"
cat >"$CONF" <<EOF
$MARK
ClusterName=rollsweep-test
SlurmctldHost=localhost
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SchedulerType=sched/backfill
# Short kill wait: a cancelled task gets SIGTERM, then SIGKILL after this many seconds.
KillWait=5
MinJobAge=300
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
StateSaveLocation=$STATE/slurmctld
SlurmdSpoolDir=$STATE/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=$LOGS/slurmctld.log
SlurmdLogFile=$LOGS/slurmd.log
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$MEM_MB State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF

alive() { [[ -f $1 ]] && kill -0 "$(cat "$1")" 2>/dev/null; }

# munge: a key, then the daemon as user munge.
if [[ ! -s /etc/munge/munge.key ]]; then
    if command -v mungekey >/dev/null; then
        mungekey --create --keyfile=/etc/munge/munge.key
    elif command -v create-munge-key >/dev/null; then
        create-munge-key -f
    else
        dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2>/dev/null
    fi
    chown munge:munge /etc/munge/munge.key
    chmod 0400 /etc/munge/munge.key
fi
install -d -o munge -g munge -m 0755 /run/munge
install -d -o munge -g munge -m 0700 /var/log/munge /var/lib/munge
if ! alive /run/munge/munged.pid; then
    runuser -u munge -- munged || broken "munged did not start (see /var/log/munge/munged.log)"
fi
for _ in $(seq 50); do munge -n >/dev/null 2>&1 && break; sleep 0.1; done
munge -n | unmunge >/dev/null 2>&1 || broken "munge does not answer"

alive /run/slurmctld.pid || slurmctld || broken "slurmctld did not start ($LOGS/slurmctld.log)"
# slurmd names its node after the host; this node is called localhost.
alive /run/slurmd.pid || slurmd -N localhost || broken "slurmd did not start ($LOGS/slurmd.log)"

# Wait until the node is idle (a node left down/drained by an earlier run is resumed).
for i in $(seq 120); do
    st=$(sinfo -h -n localhost -o %T 2>/dev/null || true)
    case $st in
        idle*) echo "slurm-up: Slurm is up (node localhost idle, $CPUS CPUs, ${MEM_MB} MB, partition debug)"; exit 0 ;;
        down*|drain*) (( i % 10 == 0 )) && scontrol update NodeName=localhost State=RESUME 2>/dev/null || true ;;
    esac
    sleep 0.5
done
echo "--- sinfo" >&2; sinfo -N -l >&2 || true
echo "--- $LOGS/slurmctld.log" >&2; tail -20 "$LOGS/slurmctld.log" >&2 || true
echo "--- $LOGS/slurmd.log" >&2; tail -20 "$LOGS/slurmd.log" >&2 || true
broken "node localhost did not become idle within 60 s (state: ${st:-no answer})"
