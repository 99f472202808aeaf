#!/usr/bin/env bash
# Writes every output a refactoring must leave byte-identical, for `cmp`:
# renders (PNG + raw HDR) of the bundled scenes, a wireframe, a gathered view,
# a PLY export, a saved solution re-rendered, and probe CSVs (solution, final
# gather, reference).
#
#     bash benches/bundled_outputs.sh BIN OUTDIR     # e.g. target/release/diffusor /tmp/before
#     for f in /tmp/before/*; do cmp -s "$f" "/tmp/after/${f##*/}" || echo "differs: ${f##*/}"; done
#
# `cb.solution` always differs between two runs: it stores the solve's wall
# time (and a checksum over it); compare `cb-from-solution.png` instead.
set -u
bin=$(realpath "$1")
out=$(mkdir -p "$2" && realpath "$2")
cd "$(dirname "$0")/.."
for s in scenes/cornell-box.ron scenes/sharp-shadow.ron scenes/stability/box-on-floor.ron \
    scenes/stability/partition.ron scenes/mcguire/CornellBox-Original.obj; do
    n=$(basename "$s"); n=${n%%.*}
    "$bin" render "$s" -o "$out/$n.png" --hdr "$out/$n.hdr" -q --threads 2 || echo "render $s failed"
done
"$bin" render scenes/cornell-box.ron -o "$out/cb-gather.png" --gather 16 --meshing uniform -q
"$bin" render scenes/cornell-box.ron -o "$out/cb-wire.png" --wireframe -q --metering mean
"$bin" solve scenes/cornell-box.ron --export "$out/cb.ply" --save "$out/cb.solution" -q
"$bin" render scenes/cornell-box.ron --solution "$out/cb.solution" -o "$out/cb-from-solution.png" -q
p=docs/cornell-probe-points.csv
"$bin" probe scenes/cornell-box.ron --points $p -o "$out/probe.csv" --meshing uniform -q
"$bin" probe scenes/cornell-box.ron --points $p -o "$out/probe-ref.csv" --reference 256 --meshing uniform -q
"$bin" probe scenes/cornell-box.ron --points $p -o "$out/probe-g.csv" --gather 16 --meshing uniform -q
