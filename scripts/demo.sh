#!/usr/bin/env bash
# `make demo`: the main job end to end on a drive simulated here (see `slam demo --help`).
set -euo pipefail
.venv/bin/slam demo --out "${1:-demo_out}"
