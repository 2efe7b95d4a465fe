#!/usr/bin/env bash
# A one-node Slurm on this machine (munged, slurmctld and slurmd, started directly: no systemd),
# to try tools/cluster/sweep-slurm.sbatch with a real scheduler. Needs root and Debian's apt-get.
#
#   tools/cluster/slurm-local.sh start    install slurm-wlm and munge if missing, write the config,
#                                         start the daemons, wait until the node is idle
#   tools/cluster/slurm-local.sh status   the daemons and the node; exit 0 when the node is up
#   tools/cluster/slurm-local.sh env      prints `export SLURM_CONF=...` for sbatch, sinfo, squeue
#   tools/cluster/slurm-local.sh stop     stop the daemons this script started, delete its directory
#
# Everything lives in $TACIT_SLURM_DIR (default /var/lib/tacit-slurm): slurm.conf, the controller's
# state, slurmd's spool, the logs and the pid files. /etc/slurm is not touched, so the clients need
# SLURM_CONF (see `env`). start and stop may be run again: they do what is still to do.
# $TACIT_SLURM_TIMEOUT (default 60) is how many seconds start waits for the node.
set -euo pipefail

dir=${TACIT_SLURM_DIR:-/var/lib/tacit-slurm}
conf=$dir/slurm.conf
timeout=${TACIT_SLURM_TIMEOUT:-60}
node=$(hostname -s)
export SLURM_CONF=$conf

die() {
    echo "slurm-local: $*" >&2
    exit 1
}

# The pid in pid file $1 if that process is alive and is daemon $2 (not a recycled pid).
alive() {
    local pid
    [ -s "$1" ] || return 1
    pid=$(cat "$1")
    [[ $pid =~ ^[0-9]+$ ]] && [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$2" ] && echo "$pid"
}

munge_works() {
    command -v munge >/dev/null && munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1
}

log_tails() {
    local f
    for f in "$dir"/log/slurmctld.log "$dir"/log/slurmd.log /var/log/munge/munged.log; do
        [ -f "$f" ] || continue
        echo "--- last lines of $f" >&2
        tail -n 15 "$f" >&2
    done
}

install_if_missing() {
    local b missing=0
    for b in slurmctld slurmd sbatch sinfo munged munge; do
        command -v "$b" >/dev/null || missing=1
    done
    [ "$missing" = 0 ] && return 0
    command -v apt-get >/dev/null || die "slurm-wlm or munge is missing and this is not a Debian machine (no apt-get)"
    echo "slurm-local: installing slurm-wlm and munge (apt-get)" >&2
    export DEBIAN_FRONTEND=noninteractive
    local log
    log=$(mktemp /tmp/slurm-local-apt.XXXXXX)
    if ! { apt-get update -qq && apt-get install -y -qq --no-install-recommends slurm-wlm munge; } \
        </dev/null >"$log" 2>&1; then
        tail -n 30 "$log" >&2
        rm -f "$log"
        die "apt-get update && apt-get install slurm-wlm munge failed (its output above)"
    fi
    rm -f "$log"
}

start_munge() {
    if munge_works; then
        return 0
    fi
    local key=/etc/munge/munge.key
    if [ ! -s "$key" ]; then
        echo "slurm-local: creating $key" >&2
        mkdir -p /etc/munge
        (umask 077 && dd if=/dev/urandom of="$key.tmp" bs=1024 count=1 status=none)
        mv "$key.tmp" "$key"
    fi
    # munged runs as the package's munge user and insists on owning its key and directories.
    chown munge:munge "$key" && chmod 0400 "$key"
    mkdir -p /run/munge /var/lib/munge /var/log/munge
    chown munge:munge /run/munge /var/lib/munge /var/log/munge
    chmod 0755 /run/munge
    chmod 0700 /var/lib/munge /var/log/munge
    runuser -u munge -- /usr/sbin/munged || die "munged did not start: $(tail -n 5 /var/log/munge/munged.log 2>/dev/null)"
    # Ours to stop: stop leaves a munged it did not start alone.
    touch "$dir/munged.ours"
    for _ in $(seq 1 50); do
        munge_works && return 0
        sleep 0.1
    done
    log_tails
    die "munged started but munge -n | unmunge does not work"
}

write_conf() {
    local cpus
    cpus=$(nproc)
    mkdir -p "$dir"/state "$dir"/spool "$dir"/log
    # Written whole to a temporary file and moved into place: never half a config.
    cat >"$conf.tmp" <<EOF
# Written by tools/cluster/slurm-local.sh: a one-node Slurm, no accounting, no cgroups.
ClusterName=tacit-local
SlurmctldHost=$node(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
SwitchType=switch/none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
MinJobAge=300
# A job asking for more than the node has is refused at sbatch instead of pending for ever, and a
# job whose afterok dependency can no longer be met (a shard failed) is cancelled, not left pending.
EnforcePartLimits=ALL
DependencyParameters=kill_invalid_depend
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=local Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
    mv "$conf.tmp" "$conf"
}

node_state() {
    sinfo -h -N -n "$node" -o %t 2>/dev/null | head -n 1
}

start() {
    [ "$(id -u)" = 0 ] || die "start needs root (it installs packages and starts munged, slurmctld and slurmd)"
    install_if_missing
    mkdir -p "$dir"
    start_munge
    if alive "$dir/slurmctld.pid" slurmctld >/dev/null && alive "$dir/slurmd.pid" slurmd >/dev/null && [ -f "$conf" ]; then
        echo "slurm-local: already running ($conf)" >&2
    else
        write_conf
        if ! alive "$dir/slurmctld.pid" slurmctld >/dev/null; then
            slurmctld -f "$conf" || { log_tails; die "slurmctld did not start"; }
        fi
        if ! alive "$dir/slurmd.pid" slurmd >/dev/null; then
            slurmd -f "$conf" -N "$node" || { log_tails; die "slurmd did not start"; }
        fi
    fi
    local t0 state=""
    t0=$(date +%s)
    while :; do
        state=$(node_state)
        case $state in
            idle | mix | alloc | comp) break ;;
        esac
        if [ $(($(date +%s) - t0)) -ge "$timeout" ]; then
            log_tails
            die "node $node is not idle after ${timeout} s (sinfo says: '${state:-nothing}')"
        fi
        sleep 0.5
    done
    echo "slurm-local: node $node is $state; export SLURM_CONF=$conf" >&2
}

# Stops daemons together, each given as NAME=PIDFILE, waiting up to 10 s for them to exit.
stop_daemons() {
    local arg pid left
    local -A pids=()
    for arg in "$@"; do
        pid=$(alive "${arg#*=}" "${arg%%=*}") || continue
        kill -TERM "$pid"
        pids[$pid]=${arg%%=*}
    done
    for _ in $(seq 1 100); do
        left=0
        for pid in "${!pids[@]}"; do kill -0 "$pid" 2>/dev/null && left=1; done
        [ "$left" = 0 ] && return 0
        sleep 0.1
    done
    for pid in "${!pids[@]}"; do
        kill -0 "$pid" 2>/dev/null || continue
        echo "slurm-local: ${pids[$pid]} (pid $pid) did not exit after SIGTERM; sending SIGKILL" >&2
        kill -KILL "$pid" 2>/dev/null || true
    done
}

stop() {
    [ "$(id -u)" = 0 ] || die "stop needs root"
    stop_daemons slurmd="$dir/slurmd.pid" slurmctld="$dir/slurmctld.pid"
    if [ -f "$dir/munged.ours" ]; then
        stop_daemons munged=/run/munge/munged.pid
    fi
    # Only a directory this script made (its slurm.conf says so) is deleted.
    if [ -d "$dir" ]; then
        if [ -f "$conf" ] && ! head -n 1 "$conf" | grep -q 'slurm-local.sh'; then
            die "$conf was not written by this script; leaving $dir alone"
        fi
        rm -rf "$dir"
    fi
    echo "slurm-local: stopped" >&2
}

status() {
    local d pid up=0
    for d in slurmctld slurmd; do
        if pid=$(alive "$dir/$d.pid" "$d"); then echo "$d: running (pid $pid)"; else echo "$d: not running"; fi
    done
    if munge_works; then echo "munged: running"; else echo "munged: not running"; fi
    if [ -f "$conf" ] && command -v sinfo >/dev/null; then
        sinfo -N -n "$node" 2>&1 || true
        case $(node_state) in idle | mix | alloc | comp) up=1 ;; esac
    fi
    [ "$up" = 1 ]
}

case ${1:-} in
    start) start ;;
    stop) stop ;;
    status) status ;;
    env) echo "export SLURM_CONF=$conf" ;;
    *)
        sed -n '2,14p' "$0" >&2
        exit 2
        ;;
esac
