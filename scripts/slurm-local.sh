#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for `carve sweep --slurm` tests
# (docs/cluster.md). Needs Debian's slurm-wlm and munge packages and root.
#
#   scripts/slurm-local.sh install   apt-get update and install slurm-wlm and munge
#   scripts/slurm-local.sh start     write /etc/slurm/slurm.conf (if absent or ours),
#                                    start munged, slurmctld and slurmd, wait for the node
#   scripts/slurm-local.sh stop      stop the daemons this script started, by their pids
#   scripts/slurm-local.sh status    show the pids and sinfo
#   scripts/slurm-local.sh running   exit 0 when all three daemons it started are running
#
# State, logs and pid files live in $CARVE_SLURM_DIR (default /tmp/carve-slurm). Only the
# pids recorded there are ever signalled.
set -euo pipefail

STATE="${CARVE_SLURM_DIR:-/tmp/carve-slurm}"
CONF=/etc/slurm/slurm.conf
MARK="# written by carve scripts/slurm-local.sh"
HOST="$(hostname -s)"

die() { echo "slurm-local: $*" >&2; exit 1; }
say() { echo "slurm-local: $*" >&2; }

alive() { # alive PIDFILE: the recorded process is running
    [[ -s "$1" ]] && kill -0 "$(cat "$1")" 2>/dev/null
}

do_install() {
    if command -v sbatch >/dev/null && command -v munged >/dev/null; then
        say "slurm-wlm and munge already installed"
        return 0
    fi
    command -v apt-get >/dev/null || die "apt-get not found: install Slurm and munge by hand (docs/cluster.md)"
    [[ "$(id -u)" == 0 ]] || die "installing needs root"
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends slurm-wlm munge
}

write_conf() {
    if [[ -e "$CONF" ]] && ! grep -qF "$MARK" "$CONF"; then
        say "$CONF exists and was not written by this script; using it as it is"
        return 0
    fi
    local cpus mem
    cpus="$(nproc)"
    # Leave 1 GiB of the machine's memory out of what Slurm may hand to jobs.
    mem="$(awk '/MemTotal/ { m = int($2 / 1024) - 1024; if (m < 512) m = 512; print m }' /proc/meminfo)"
    mkdir -p /etc/slurm
    cat >"$CONF" <<EOF
$MARK
# A single-node cluster for tests: no cgroups (no cgroup.conf), no accounting.
ClusterName=carve-local
SlurmctldHost=$HOST
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/slurmd
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=$STATE/slurmctld.log
SlurmdLogFile=$STATE/slurmd.log
NodeName=$HOST CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
    say "wrote $CONF (node $HOST, $cpus CPUs, $mem MiB)"
}

start() {
    command -v slurmctld >/dev/null || die "slurmctld not found: run '$0 install' first"
    command -v munged >/dev/null || die "munged not found: run '$0 install' first"
    mkdir -p "$STATE/ctld" "$STATE/slurmd"
    write_conf

    # munge: a key owned by the munge user, the daemon run as that user.
    if [[ ! -s /etc/munge/munge.key ]]; then
        mkdir -p /etc/munge
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none
    fi
    chown munge:munge /etc/munge/munge.key
    chmod 400 /etc/munge/munge.key
    install -d -o munge -g munge -m 0755 /run/munge
    install -d -o munge -g munge -m 0700 /var/log/munge /var/lib/munge
    if alive "$STATE/munged.pid"; then
        say "munged already running (pid $(cat "$STATE/munged.pid"))"
    else
        runuser -u munge -- /usr/sbin/munged --pid-file=/run/munge/munged.pid
        for _ in $(seq 50); do [[ -s /run/munge/munged.pid ]] && break; sleep 0.1; done
        cp /run/munge/munged.pid "$STATE/munged.pid"
        say "munged started (pid $(cat "$STATE/munged.pid"))"
    fi

    if alive "$STATE/slurmctld.pid"; then
        say "slurmctld already running (pid $(cat "$STATE/slurmctld.pid"))"
    else
        rm -f "$STATE/slurmctld.pid"
        /usr/sbin/slurmctld -i
        for _ in $(seq 100); do [[ -s "$STATE/slurmctld.pid" ]] && break; sleep 0.1; done
        alive "$STATE/slurmctld.pid" || die "slurmctld did not start; see $STATE/slurmctld.log"
        say "slurmctld started (pid $(cat "$STATE/slurmctld.pid"))"
    fi
    if alive "$STATE/slurmd.pid"; then
        say "slurmd already running (pid $(cat "$STATE/slurmd.pid"))"
    else
        rm -f "$STATE/slurmd.pid"
        /usr/sbin/slurmd
        for _ in $(seq 100); do [[ -s "$STATE/slurmd.pid" ]] && break; sleep 0.1; done
        alive "$STATE/slurmd.pid" || die "slurmd did not start; see $STATE/slurmd.log"
        say "slurmd started (pid $(cat "$STATE/slurmd.pid"))"
    fi

    # Wait for the node to come up idle (a node left down by an earlier run is resumed).
    local state=""
    for i in $(seq 60); do
        state="$(sinfo -h -n "$HOST" -o %T 2>/dev/null | head -n1 || true)"
        case "$state" in
            idle*|mixed*|allocated*) say "node $HOST is $state"; return 0 ;;
            down*|drain*) scontrol update nodename="$HOST" state=resume 2>/dev/null || true ;;
        esac
        sleep 0.5
    done
    die "node $HOST not up after 30 s (state '${state}'); see $STATE/slurmctld.log and $STATE/slurmd.log"
}

stop_one() { # stop_one NAME PIDFILE
    local name="$1" file="$2" pid
    if ! alive "$file"; then
        rm -f "$file"
        return 0
    fi
    pid="$(cat "$file")"
    kill "$pid" 2>/dev/null || true
    for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    if kill -0 "$pid" 2>/dev/null; then
        kill -9 "$pid" 2>/dev/null || true
    fi
    rm -f "$file"
    say "$name stopped (pid $pid)"
}

stop() {
    stop_one slurmd "$STATE/slurmd.pid"
    stop_one slurmctld "$STATE/slurmctld.pid"
    stop_one munged "$STATE/munged.pid"
}

status() {
    for d in munged slurmctld slurmd; do
        if alive "$STATE/$d.pid"; then echo "$d: pid $(cat "$STATE/$d.pid")"; else echo "$d: not running"; fi
    done
    sinfo 2>/dev/null || true
}

running() {
    alive "$STATE/munged.pid" && alive "$STATE/slurmctld.pid" && alive "$STATE/slurmd.pid"
}

case "${1:-}" in
    running) running ;;
    install) do_install ;;
    start) start ;;
    stop) stop ;;
    status) status ;;
    *) die "usage: $0 install|start|stop|status|running" ;;
esac
