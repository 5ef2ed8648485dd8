#!/usr/bin/env bash
# Benchmark the ground station, relay, simulator, graph and recorder:
#   scripts/bench.sh [--quick] [--out DIR] [--only mpc,lssvr,relay,sim,graph,recorder]
# Writes DIR/bench.json, DIR/bench.md and DIR/bench.png (default results/bench).
# Keys and method: bench/README.md. --quick runs in under a minute (graph skipped).
# Uses ROS_DOMAIN_IDs 160..175 (lock files shared with the tests), localhost only.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
netuav_prepare
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
exec python3 "$NETUAV_ROOT/bench/run_bench.py" "$@"
