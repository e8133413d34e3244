#!/usr/bin/env bash
# The dam-break angle of repose from the same settled packings in carve (four contact
# readings), LAMMPS gran/hooke/history and LIGGGHTS 3.8 tangential history (README.md,
# "dam-break"):
#   docs/bench/peers/run_dambreak.sh [DIR] [SEEDS] [FLOW_S] [SNOW.ron]
# SNOW.ron defaults to scenarios/calibrated/snow.ron (the material of the documented
# tables). PEERS (default "lammps liggghts") picks the peer codes: LAMMPS is installed
# (Debian package) if missing; LIGGGHTS runs after LAMMPS when `liggghts` is installed.
# Prints one Markdown table per peer and keeps them in DIR/table.md; wall times of the
# peer runs in DIR/times.txt. About 10 s of CPU per seed and code per 1.5 s of flow here.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
dir="${1:-/tmp/carve-dambreak}"; seeds="${2:-10}"; flow="${3:-1.5}"
snow="${4:-$here/../../../scenarios/calibrated/snow.ron}"
peers="${PEERS:-lammps liggghts}"
case " $peers " in *" lammps "*)
    command -v lmp >/dev/null || { apt-get update && apt-get install -y lammps; } ;;
esac
cargo run --release -p carve-calibrate --example dam_break_peers -- export "$dir" "$seeds" "$flow" "$snow"
: >"$dir/times.txt"
case " $peers " in *" lammps "*)
    for v in "$dir"/seed-[0-9]*.vars; do
        case "$v" in *.lig.vars) continue ;; esac
        start=$(date +%s%N)
        # shellcheck disable=SC2046
        lmp -log "${v%.vars}.log" -screen none -in "$here/in.dambreak.lmp" $(cat "$v")
        echo "lammps $(basename "${v%.vars}") $(( ($(date +%s%N) - start) / 1000000 )) ms" >>"$dir/times.txt"
    done ;;
esac
case " $peers " in *" liggghts "*)
    if command -v liggghts >/dev/null; then
        for v in "$dir"/seed-*.lig.vars; do
            start=$(date +%s%N)
            # One process, no mpirun. Not `-screen none`: LIGGGHTS 3.8's fix mesh/surface
            # then crashes (segmentation fault); the screen copy of the log is dropped
            # instead, OpenMPI's start-up chatter goes to the .err file.
            # shellcheck disable=SC2046
            liggghts -log "${v%.vars}.log" -in "$here/in.dambreak.lig" $(cat "$v") >/dev/null 2>"${v%.vars}.err"
            echo "liggghts $(basename "${v%.lig.vars}") $(( ($(date +%s%N) - start) / 1000000 )) ms" >>"$dir/times.txt"
        done
    else
        echo "run_dambreak.sh: liggghts not installed, LIGGGHTS skipped" >&2
    fi ;;
esac
cargo run --release -p carve-calibrate --example dam_break_peers -- measure "$dir" | tee "$dir/table.md"
