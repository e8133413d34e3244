#!/usr/bin/env bash
# carve against LAMMPS on the carving bed, back to back on one machine.
#
#   cargo build --release -p xtask
#   docs/bench/peers/carving_vs_lammps.sh [ROUNDS] > results.jsonl
#
# Each round runs, in turn: carve's `carving-bed` case on 1 and 2 threads with the
# baseline copies of the step, the same with the AVX2 copies (`--vector-units avx2`) and
# with the widest this processor has (`--vector-units detect`: AVX-512 where present),
# then LAMMPS `gran/hooke/history` (`in.carving.lmp`) on 1 and
# 2 ranks, all on the same settled bed (exported by carve on the first round). Interleaving
# puts any change of load on every code alike. One JSON object per timed run on stdout
# (LAMMPS: its `Loop time`); the best of each (code, threads) and the speed ratios on
# stderr. Installs nothing: `lmp` and `mpirun` must be on the PATH (`run_peers.sh`
# installs them from Debian's packages).
set -euo pipefail
rounds="${1:-2}"
steps="${STEPS:-2000}"
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../../.." && pwd)"
xtask="${XTASK:-$root/target/release/xtask}"
data="${DATA:-/tmp/carve-peers/carving.data}"
mkdir -p "$(dirname "$data")"
command -v lmp >/dev/null || { echo "lmp not found: run run_peers.sh once to install LAMMPS" >&2; exit 1; }
[[ -x "$xtask" ]] || { echo "$xtask not found: cargo build --release -p xtask" >&2; exit 1; }
if [[ ! -s "$data" ]]; then
    "$xtask" bench --case carving-bed --threads 1 --steps 10 --export-lammps "$data" >/dev/null
fi
out="$(mktemp)"
lammps() {
    local ranks="$1" log
    log="$(mktemp)"
    if [[ "$ranks" == 1 ]]; then
        lmp -in "$here/in.carving.lmp" -var data "$data" -var nsteps "$steps" -log none >"$log"
    else
        mpirun -np "$ranks" --allow-run-as-root lmp -in "$here/in.carving.lmp" \
            -var data "$data" -var nsteps "$steps" -log none >"$log"
    fi
    awk -v r="$ranks" -v n="$steps" '/^Loop time of/{t=$4}
        END{printf "{\"code\":\"lammps\",\"threads\":%d,\"steps\":%d,\"wall_s\":%s}\n", r, n, t}' "$log"
    rm -f "$log"
}
for _ in $(seq "$rounds"); do
    for units in baseline avx2 detect; do
        "$xtask" bench --case carving-bed --threads 1,2 --steps "$steps" --vector-units "$units" \
            2>/dev/null | sed "s/^{/{\"code\":\"carve-$units\",/"
    done
    lammps 1
    lammps 2
done | tee "$out"
echo "load at the end: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
python3 - "$out" <<'PY' >&2
import json, sys
best = {}
for line in open(sys.argv[1]):
    r = json.loads(line)
    k = (r["code"], r["threads"])
    best[k] = min(best.get(k, float("inf")), r["wall_s"])
for (code, t), w in sorted(best.items()):
    print(f"{code:16s} {t} thread(s): best {w:.2f} s")
for t in (1, 2):
    lmp = best.get(("lammps", t))
    for code in ("carve-baseline", "carve-avx2", "carve-detect"):
        c = best.get((code, t))
        if lmp and c:
            print(f"{code} / LAMMPS speed at {t}: {lmp / c:.2f}x")
PY
rm -f "$out"
