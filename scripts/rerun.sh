#!/usr/bin/env bash
# Re-run a recorded graph run in-process and print how far the two are apart:
#   scripts/rerun.sh BAG
# The bag's experiment (scenario, seed, options; netuav_sim.experiment) is
# flown by the in-process simulator; each UAV's ground truth is compared with
# it at every control tick (max and RMS position difference, tracking error
# of both). A bag without an experiment is one line and exit 2.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
netuav_prepare
netuav_ros2_run netuav_sim rerun "$@"
