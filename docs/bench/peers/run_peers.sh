#!/usr/bin/env bash
# Peer benchmark for the `paper-bed` case: LAMMPS (gran/hooke/history) and
# LIGGGHTS 3.8 (gran model hooke/stiffness tangential history), 1 and 2 MPI ranks,
# for two integrator variants (see README.md).
#
# Prints one JSON object per timed run on stdout, e.g.
#   {"case":"paper-bed","code":"lammps","particles":22821,"steps":2000,"threads":1,...}
# Settling diagnostics and the best/median summary go to stderr.
#
# Environment (defaults in brackets):
#   WORKDIR   scratch directory for data, restarts and logs [/tmp/carve-peers]
#   VARIANTS  "norotation" (fix nve: translation only, the paper's literal mu_r law;
#             the bed comes to rest) and/or "rolling" (fix nve/sphere, no rolling
#             resistance: the spheres roll down the slope) ["norotation rolling"]
#   NSETTLE_norotation  settling steps for that variant [5000]
#   NSETTLE_rolling     settling steps for that variant [30000]
#   NSTEPS    timed steps [2000]
#   REPEATS   repeats per (code, ranks) [3]
# Each JSON line also carries load1_before/after (1-min load average) and
# other_cpu_busy: cores' worth of CPU used by other processes during the run, and
# steal: cores' worth taken by the hypervisor (as the guest kernel reports it).
#   RANKS     MPI rank counts to time ["1 2"]
#   CODES     codes to time ["lammps liggghts"]
#   MAXLOAD   wait while the 1-min load average exceeds this [1.5]
#   MAXWAIT   give up waiting for low load after this many seconds and run anyway [300]
#   SETTLE_NP MPI ranks used for settling (not timed) [2]
#   NICE      niceness of the timed runs, e.g. -10 (root) to keep other developers'
#             compiles from taking a core from an MPI rank during the seconds of a
#             timed loop; recorded in each JSON line [0]
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
WORKDIR="${WORKDIR:-/tmp/carve-peers}"
VARIANTS="${VARIANTS:-norotation rolling}"
NSETTLE_norotation="${NSETTLE_norotation:-5000}"
NSETTLE_rolling="${NSETTLE_rolling:-30000}"
NSTEPS="${NSTEPS:-2000}"
REPEATS="${REPEATS:-3}"
RANKS="${RANKS:-1 2}"
CODES="${CODES:-lammps liggghts}"
MAXLOAD="${MAXLOAD:-1.5}"
MAXWAIT="${MAXWAIT:-300}"
SETTLE_NP="${SETTLE_NP:-2}"
NICE="${NICE:-0}"
N=22821

log() { echo "[run_peers] $*" >&2; }

# --- install -----------------------------------------------------------------
need_pkgs=()
command -v lmp >/dev/null 2>&1 || need_pkgs+=(lammps)
command -v liggghts >/dev/null 2>&1 || command -v lmp_auto >/dev/null 2>&1 || need_pkgs+=(liggghts)
command -v mpirun >/dev/null 2>&1 || need_pkgs+=(openmpi-bin)
if [ "${#need_pkgs[@]}" -gt 0 ]; then
    log "installing ${need_pkgs[*]} (apt)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update
    apt-get install -y "${need_pkgs[@]}" >&2
fi
LMP="$(command -v lmp)"
LIG="$(command -v liggghts || command -v lmp_auto)"

# --- inputs --------------------------------------------------------------------
mkdir -p "$WORKDIR"
cp "$HERE"/*.lmp "$HERE"/*.lig "$WORKDIR"/
cd "$WORKDIR"
python3 "$HERE/make_bed.py" bed.data --n "$N" >&2
python3 "$HERE/make_bed.py" bed3.data --n "$N" --types 3 >/dev/null

mpi() { # mpi NP CMD...
    local np="$1"; shift
    if [ "$np" -eq 1 ]; then "$@"; else
        mpirun -np "$np" --allow-run-as-root --oversubscribe --bind-to core "$@"
    fi
}

load1() { cut -d' ' -f1 /proc/loadavg; }

mpi_prefix() { # the launcher words for NP ranks (empty for 1)
    if [ "$1" -gt 1 ]; then
        echo "mpirun -np $1 --allow-run-as-root --oversubscribe --bind-to core"
    fi
}

wait_low_load() {
    local waited=0
    while awk -v l="$(load1)" -v m="$MAXLOAD" 'BEGIN{exit !(l>m)}'; do
        if [ "$waited" -ge "$MAXWAIT" ]; then
            log "load $(load1) > $MAXLOAD after ${waited}s; running anyway"
            return
        fi
        sleep 15; waited=$((waited + 15))
    done
}

# last thermo row of a log: Step Atoms c_vmax ...
last_thermo() { awk '/^ *Step/{h=1;next} /^Loop time/{h=0} h&&$1~/^[0-9]+$/{row=$0} END{print row}' "$1"; }
loop_time() { awk '/^Loop time of/{t=$4} END{print t}' "$1"; }

# --- settle, then time -------------------------------------------------------
export OMP_NUM_THREADS=1
results="$WORKDIR/results.jsonl"
: > "$results"
for variant in $VARIANTS; do
    case "$variant" in
        norotation) integrator=nve;        nsettle="$NSETTLE_norotation" ;;
        rolling)    integrator=nve/sphere; nsettle="$NSETTLE_rolling" ;;
        *) log "unknown variant $variant"; exit 2 ;;
    esac
    for code in $CODES; do
        case "$code" in
            lammps)   exe="$LMP"; sin=in.settle.lmp; tin=in.time.lmp; data=bed.data ;;
            liggghts) exe="$LIG"; sin=in.settle.lig; tin=in.time.lig; data=bed3.data ;;
            *) log "unknown code $code"; exit 2 ;;
        esac
        rst="settled.$variant.$code.restart"
        if [ -s "$rst" ] && [ "$(cat "$rst.nsettle" 2>/dev/null)" = "$nsettle" ]; then
            log "$variant/$code: reusing $rst ($nsettle settle steps)"
        else
            log "$variant/$code: settling $nsettle steps on $SETTLE_NP ranks"
            mpi "$SETTLE_NP" "$exe" -in "$sin" -var data "$data" -var nsettle "$nsettle" \
                -var restart "$rst" -var integrator "$integrator" \
                -log "settle.$variant.$code.log" -screen none >&2
            echo "$nsettle" > "$rst.nsettle"
        fi
        log "$variant/$code settled; last thermo row (step atoms vmax ...): $(last_thermo "settle.$variant.$code.log")"
        for np in $RANKS; do
            for rep in $(seq 1 "$REPEATS"); do
                wait_low_load
                lg="time.$variant.$code.np$np.r$rep.log"
                # run under a small Python wrapper that also measures how busy the
                # machine's other processes were during the run (from /proc/stat,
                # minus this run's own CPU time): other_cpu_busy = cores' worth.
                python3 - "$variant" "$code" "$np" "$NSTEPS" "$lg" "$nsettle" "$NICE" \
                    "$(mpi_prefix "$np")" "$exe" -in "$tin" -var restart "$rst" \
                    -var nsteps "$NSTEPS" -var integrator "$integrator" \
                    -log "$lg" -screen none <<'PY' | tee -a "$results"
import json, os, resource, subprocess, sys, time
variant, code, np_, steps, lg, nsettle, nice, prefix = sys.argv[1:9]
cmd = prefix.split() + sys.argv[9:]
if int(nice) != 0:
    cmd = ["nice", "-n", nice] + cmd
hz = os.sysconf("SC_CLK_TCK")

def busy():
    f = [int(x) for x in open("/proc/stat").readline().split()[1:]]
    # (user..softirq less idle, iowait; steal) in seconds
    return (sum(f[:7]) - f[3] - f[4]) / hz, f[7] / hz

load0 = os.getloadavg()[0]
(b0, s0), t0 = busy(), time.time()
r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
subprocess.run(cmd, check=True, stdout=sys.stderr)  # keep stdout for JSON only
r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
(b1, s1), t1 = busy(), time.time()
own = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
other = max(0.0, (b1 - b0) - own) / (t1 - t0)
steal = (s1 - s0) / (t1 - t0)
wall = vmax = None
for line in open(lg):
    if line.startswith("Loop time of"):
        wall = float(line.split()[3])
rows, on = [], False
for line in open(lg):
    s = line.split()
    if s[:1] == ["Step"]:
        on = True
    elif line.startswith("Loop time"):
        on = False
    elif on and s and s[0].isdigit():
        rows.append(s)
vmax = float(rows[-1][2])
n = 22821
print(json.dumps({
    "case": "paper-bed", "code": code, "particles": n, "steps": int(steps),
    "threads": int(np_), "parallel": "mpi" if int(np_) > 1 else "serial",
    "wall_s": wall, "particle_steps_per_s": round(n * int(steps) / wall),
    "variant": variant, "settle_steps": int(nsettle),
    "load1_before": round(load0, 2), "load1_after": round(os.getloadavg()[0], 2),
    "other_cpu_busy": round(other, 2), "steal": round(steal, 2), "nice": int(nice), "vmax_end_m_s": vmax,
}, separators=(",", ":")), flush=True)
PY
            done
        done
    done
done

# --- summary (stderr) ----------------------------------------------------------
python3 - "$results" >&2 <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
keys = sorted({(r["variant"], r["code"], r["threads"]) for r in rows})
print("variant     code      ranks  best_wall_s  median_wall_s  best_Mps/s  median_Mps/s  load1(min..max)  other_busy(min..max)")
for var, code, th in keys:
    rs = [r for r in rows if r["variant"] == var and r["code"] == code and r["threads"] == th]
    w = [r["wall_s"] for r in rs]
    p = [r["particle_steps_per_s"] for r in rs]
    loads = [r["load1_before"] for r in rs] + [r["load1_after"] for r in rs]
    other = [r.get("other_cpu_busy", float("nan")) for r in rs]
    print("%-11s %-9s %5d  %11.3f  %13.3f  %10.2f  %12.2f  %.2f..%.2f  %.2f..%.2f" % (
        var, code, th, min(w), statistics.median(w), max(p) / 1e6, statistics.median(p) / 1e6,
        min(loads), max(loads), min(other), max(other)))
PY
