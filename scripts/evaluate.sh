#!/usr/bin/env bash
# Metrics and plots of a recorded graph run:
#   scripts/evaluate.sh BAG [--out DIR] [--config SCENARIO]
# Prints a results table (tracking error per UAV, realized vs configured
# delays, MPC solve time) and writes summary.json and trajectories.png.
#   scripts/evaluate.sh BAG --table DIR
# Instead writes the bag as tables: one CSV per message type in DIR, one row
# per message, flattened fields, times in seconds.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
netuav_prepare
netuav_ros2_run netuav_sim evaluate_bag "$@"
