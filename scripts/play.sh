#!/usr/bin/env bash
# Replay a recorded bag: scripts/play.sh BAG [-r|--rate R] [--topics /a /b]
#   [--remap /old:=/new ...] [--start-offset S] [-l|--loop] [--clock [HZ]] [--wait-subscribers T]
#   [--delay D] [--ros-args ...]   (see: scripts/play.sh --help)
set -euo pipefail
# shellcheck source=lib/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
netuav_prepare
netuav_ros2_run netuav_bag player "$@"
