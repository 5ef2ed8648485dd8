#!/usr/bin/env bash
# Repair the bag of a killed recorder: scripts/recover_bag.sh BAG
# Rewrites BAG's .mcap as a complete indexed file, rewrites metadata.yaml and
# prints the recovered message counts per topic.
set -euo pipefail
# shellcheck source=lib/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
netuav_prepare
netuav_ros2_run netuav_bag recover_bag "$@"
