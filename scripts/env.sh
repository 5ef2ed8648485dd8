# shellcheck shell=bash
# Put an interactive shell into the project's environment:
#   source scripts/env.sh
# ROS 2 Jazzy (system or the project's virtual environment), the built
# workspace, localhost-only discovery. Sets up and builds first if needed.
# Afterwards `ros2 run netuav_ground ground_station` works where the ros2
# CLI exists, and `ros2_run netuav_ground ground_station` everywhere.
if [ "${BASH_SOURCE[0]}" = "$0" ]; then
  echo "scripts/env.sh must be sourced: source scripts/env.sh" >&2
  exit 2
fi
# shellcheck source=lib/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
if netuav_prepare; then
  netuav_log "environment ready: $(netuav_environment_kind) ROS 2 jazzy, ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}, discovery ${ROS_AUTOMATIC_DISCOVERY_RANGE}"
else
  netuav_error "environment not ready (see the message above)"
fi
