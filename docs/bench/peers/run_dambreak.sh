#!/usr/bin/env bash
# The dam-break angle of repose from the same settled packings in carve (three contact
# readings) and LAMMPS gran/hooke/history (README.md, "dam-break"):
#   docs/bench/peers/run_dambreak.sh [DIR] [SEEDS] [FLOW_S]
# Installs lammps (Debian package) if missing. Prints the Markdown table and keeps it in
# DIR/table.md. About 10 s of CPU per seed and code on this machine.
set -euo pipefail
dir="${1:-/tmp/carve-dambreak}"; seeds="${2:-10}"; flow="${3:-1.5}"
here="$(cd "$(dirname "$0")" && pwd)"
command -v lmp >/dev/null || { apt-get update && apt-get install -y lammps; }
cargo run --release -p carve-calibrate --example dam_break_peers -- export "$dir" "$seeds" "$flow"
for v in "$dir"/seed-*.vars; do
    # shellcheck disable=SC2046
    lmp -log "${v%.vars}.log" -screen none -in "$here/in.dambreak.lmp" $(cat "$v")
done
cargo run --release -p carve-calibrate --example dam_break_peers -- measure "$dir" | tee "$dir/table.md"
