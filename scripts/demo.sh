#!/usr/bin/env bash
# `make demo`: the most complete job that exists so far, on data the simulator makes here
# (the mapper, `slam run`, comes with its issue).
set -euo pipefail
out=${1:-demo_out}
bin=.venv/bin
$bin/slam simulate "$out/sim" --scenario row --vegetation low --seconds 15 --stats
$bin/slam info "$out/sim/run.bag"
$bin/slam score-filter "$out/sim/run.bag" --config ransac_ground
$bin/slam evaluate "$out/sim/reference_tum.txt" --reference "$out/sim/run.bag" \
    --qualities rtk_fixed,rtk_float --align none --out "$out/gnss_vs_truth"
echo "demo: bag, truth, labels and top-down map in $out/sim/; how the simulated RTK fixes compare"
echo "with the true trajectory in $out/gnss_vs_truth/report.md"
