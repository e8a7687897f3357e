#!/usr/bin/env bash
# `make demo`: the most complete job that exists so far, on data the simulator makes here.
set -euo pipefail
out=${1:-demo_out}
bin=.venv/bin
$bin/slam simulate "$out/sim" --scenario row --vegetation low --seconds 15 --stats
$bin/slam info "$out/sim/run.bag"
echo "demo: bag, reference trajectory, labels and GNSS truth in $out/sim/"
