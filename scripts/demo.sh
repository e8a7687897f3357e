#!/usr/bin/env bash
# `make demo`: the most complete job that exists so far, on data made here.
set -euo pipefail
out=${1:-demo_out}
bin=.venv/bin
mkdir -p "$out"
$bin/python scripts/make_demo_bag.py "$out/demo.bag"
$bin/slam info "$out/demo.bag"
