#!/usr/bin/env bash
# Stop the single-node Slurm that scripts/slurm-up.sh started: slurmd, slurmctld, munged,
# each by its pid file (nothing else is signalled). Exits 0 when they are all gone, also
# when they were not running; 1 if one would not stop.
set -uo pipefail

stop() { # name pidfile
    local name=$1 pidfile=$2 pid
    [[ -f $pidfile ]] || return 0
    pid=$(cat "$pidfile")
    if [[ -n $pid ]] && kill -0 "$pid" 2>/dev/null; then
        kill -TERM "$pid"
        for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        if kill -0 "$pid" 2>/dev/null; then
            echo "slurm-down: $name (pid $pid) ignored SIGTERM for 10 s; sending SIGKILL" >&2
            kill -KILL "$pid" 2>/dev/null
            sleep 0.5
            kill -0 "$pid" 2>/dev/null && { echo "slurm-down: $name (pid $pid) will not stop" >&2; return 1; }
        fi
        echo "slurm-down: stopped $name (pid $pid)"
    fi
    rm -f "$pidfile"
}

rc=0
stop slurmd /run/slurmd.pid || rc=1
stop slurmctld /run/slurmctld.pid || rc=1
stop munged /run/munge/munged.pid || rc=1
exit $rc
