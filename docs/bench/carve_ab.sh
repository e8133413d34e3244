#!/usr/bin/env bash
# A/B timing of carve-dem builds on the paper-bed case, for a shared, loaded machine.
#
#   cargo build --release -p carve-dem --example paper_bed
#   cp target/release/examples/paper_bed /tmp/ab/new      # and an older build as /tmp/ab/old
#   docs/bench/carve_ab.sh time 5 1,2 /tmp/ab/old /tmp/ab/new
#   docs/bench/carve_ab.sh instr /tmp/ab/old /tmp/ab/new
#
# time ROUNDS THREADS BIN...: runs the binaries in turn ROUNDS times (interleaved, so that
#   a change of load hits all of them alike) and prints each one's best wall time, best CPU
#   time and the state checksums (equal checksums: bit-identical results).
# instr BIN...: instructions per particle-step from valgrind's cachegrind, which do not
#   depend on the load: the difference between 100 and 0 timed steps after 300 settling
#   steps, one thread (RAYON_NUM_THREADS=1 so that no idle pool spins).
set -euo pipefail
N=22821
mode="${1:?time or instr}"; shift
case "$mode" in
time)
    rounds="$1"; threads="$2"; shift 2
    out="$(mktemp)"
    for _ in $(seq "$rounds"); do
        for b in "$@"; do "$b" 2000 "$threads" 3000 bed | sed "s|^|$b |"; done
    done > "$out"
    echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
    python3 - "$out" <<'PY'
import json, sys
rows = {}
for line in open(sys.argv[1]):
    b, j = line.split(' ', 1)
    j = json.loads(j)
    rows.setdefault((b, j['threads']), []).append(j)
for (b, t), js in rows.items():
    w = min(x['wall_s'] for x in js)
    c = min(x.get('cpu_s', float('nan')) for x in js)
    sums = sorted({x['checksum'] for x in js})
    print(f"{b} threads={t} runs={len(js)} best wall {w:.3f} s = {22821 * 2000 / w:.3e} "
          f"particle-steps/s, best cpu {c:.2f} s, checksum {' '.join(sums)}")
PY
    rm -f "$out"
    ;;
instr)
    for b in "$@"; do
        ir() {
            RAYON_NUM_THREADS=1 valgrind --tool=cachegrind --cache-sim=no \
                --cachegrind-out-file=/dev/null "$b" "$1" 1 300 bed 2>&1 >/dev/null |
                awk '/I +refs/{gsub(",", "", $4); print $4}'
        }
        a="$(ir 0)"; z="$(ir 100)"
        echo "$b: $(( (z - a) / (100 * N) )) instructions per particle-step"
    done
    ;;
*) echo "usage: $0 time ROUNDS THREADS BIN... | instr BIN..." >&2; exit 2 ;;
esac
