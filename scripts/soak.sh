#!/usr/bin/env bash
# Soak test of the node graph: scripts/soak.sh [--minutes M] [--uavs N] [--mode MODE] [--report FILE] [--faults [--seed S]]
# Four UAVs for ten minutes by default; checks memory (RSS slope after
# warm-up), ground-station deadline misses and the bag (tests/soak/test_soak.py,
# which is skipped in the default suite). Prints the report (JSON).
# --faults: the same graph under seeded faults (link cuts, a vehicle kill and restart, a flood
# burst, a clock jump; tests/soak/test_soak_faults.py): bag, memory slopes, exit codes.
#   scripts/soak.sh --shutdown-cycles N [--load-every K]
# instead starts and stops the 2-UAV graph N times (tests/test_shutdown.py; 10
# in the default suite), every K-th run (default 2) with a busy process per core.
set -euo pipefail
# shellcheck source=lib/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
minutes=10; uavs=4; mode=linear; report=""; cycles=""; load_every=2; faults=""; seed=15
usage() { sed -n '2,10p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
  case "$1" in
    --minutes) minutes="$2"; shift 2 ;;
    --uavs) uavs="$2"; shift 2 ;;
    --mode) mode="$2"; shift 2 ;;
    --report) report="$2"; shift 2 ;;
    --shutdown-cycles) cycles="$2"; shift 2 ;;
    --load-every) load_every="$2"; shift 2 ;;
    --faults) faults=1; shift ;;
    --seed) seed="$2"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) netuav_error "unknown option $1"; usage >&2; exit 2 ;;
  esac
done
[[ "$minutes" =~ ^[0-9]+([.][0-9]+)?$ ]] || { netuav_error "--minutes must be a number, got '$minutes'"; exit 2; }
[[ "$uavs" =~ ^[1-9][0-9]*$ ]] || { netuav_error "--uavs must be an integer >= 1, got '$uavs'"; exit 2; }
[[ "$seed" =~ ^[0-9]+$ ]] || { netuav_error "--seed must be an integer >= 0, got '$seed'"; exit 2; }
if [ -n "$cycles" ]; then
  [[ "$cycles" =~ ^[1-9][0-9]*$ ]] || { netuav_error "--shutdown-cycles must be an integer >= 1, got '$cycles'"; exit 2; }
  [[ "$load_every" =~ ^[0-9]+$ ]] || { netuav_error "--load-every must be an integer >= 0, got '$load_every'"; exit 2; }
  netuav_prepare
  export NETUAV_SHUTDOWN_CYCLES="$cycles" NETUAV_SHUTDOWN_LOAD_EVERY="$load_every"
  export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
  netuav_log "soak: the 2-UAV graph started and stopped $cycles times; a busy process per core in every ${load_every}-th run (0: none)"
  cd "$NETUAV_ROOT"
  exec python3 -m pytest tests/test_shutdown.py -q -s -p no:cacheprovider
fi
netuav_prepare
# The mode (any installed estimator) and the fleet size, checked by the code the nodes run.
if ! msg="$(netuav_ros2_run netuav_sim check_scenario "$NETUAV_ROOT/netuav_sim/config/step.yaml" \
    --n-uav "$uavs" --mode "$mode" 2>&1)"; then
  netuav_error "$(printf '%s' "$msg" | grep -v 'pybullet build time' | tail -n 1)"; exit 2
fi
export NETUAV_SOAK=1 NETUAV_SOAK_MINUTES="$minutes" NETUAV_SOAK_UAVS="$uavs" NETUAV_SOAK_MODE="$mode"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
[ -n "$report" ] && export NETUAV_SOAK_REPORT="$(cd "$(dirname "$report")" && pwd)/$(basename "$report")"
cd "$NETUAV_ROOT"
if [ -n "$faults" ]; then
  export NETUAV_SOAK_FAULTS=1 NETUAV_SOAK_SEED="$seed"
  netuav_log "soak under faults: $uavs UAVs for $minutes min, compensation $mode, fault times from seed $seed"
  exec python3 -m pytest tests/soak/test_soak_faults.py -q -s -p no:cacheprovider
fi
netuav_log "soak: $uavs UAVs for $minutes min, compensation $mode"
exec python3 -m pytest tests/soak/test_soak.py -q -s -p no:cacheprovider
