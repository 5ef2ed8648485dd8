#!/usr/bin/env bash
# Run the ROS 2 node graph of one scenario and record it:
#   scripts/run_graph.sh [--config FILE] [--n-uav N] [--duration S] [--out DIR]
#                        [--mode METHOD] [--fleet] [--lockstep] [--foxglove [PORT]]
#                        (installed methods: check_scenario --list-estimators)
# Starts the recorder, the delay relay, one vehicle per UAV and the ground
# station, each with `ros2 run` (or the project's stand-in), waits for the
# duration, stops them in order (recorder last) and prints where the bag is
# (python3 -m netuav_sim.launcher does it; this script sets up and checks).
# Ctrl-C at any time stops everything the same way and leaves a valid bag.
# --foxglove [PORT] also starts the Foxglove bridge (netuav_bag foxglove_bridge)
# on ws://127.0.0.1:PORT (default 8765) to watch the run live in the Foxglove app.
# --fleet runs every vehicle in one process (netuav_vehicle fleet: one node per UAV, one executor).
# --lockstep runs on simulated time (netuav_sim lockstep_clock): every tick waits until every node
# has finished it, so no deadline is missed and the numbers do not depend on the machine;
# --duration is then simulated seconds, and the run ends when the last tick is done.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"

config="$NETUAV_ROOT/netuav_sim/config/step.yaml"
n_uav=""
duration=30
out=""
mode=""
foxglove=""
fleet=""
lockstep=""
usage() { sed -n '2,16p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
  case "$1" in
    --config) config="$2"; shift 2 ;;
    --n-uav) n_uav="$2"; shift 2 ;;
    --duration) duration="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --mode) mode="$2"; shift 2 ;;
    --foxglove)
      if [[ "${2:-}" =~ ^[0-9]+$ ]]; then foxglove="$2"; shift 2; else foxglove=8765; shift; fi ;;
    --fleet) fleet=1; shift ;;
    --lockstep) lockstep=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) netuav_error "unknown option $1"; usage >&2; exit 2 ;;
  esac
done
if [ -n "$foxglove" ] && { [ "$foxglove" -lt 1 ] || [ "$foxglove" -gt 65535 ]; }; then
  netuav_error "--foxglove PORT must be in 1..65535, got '$foxglove'"; exit 2
fi
[ -f "$config" ] || { netuav_error "--config: no such scenario file: $config"; exit 2; }
config="$(cd "$(dirname "$config")" && pwd)/$(basename "$config")"
[[ "$duration" =~ ^[0-9]+([.][0-9]+)?$ ]] || { netuav_error "--duration must be a number of seconds, got '$duration'"; exit 2; }
if [ -n "$n_uav" ] && ! [[ "$n_uav" =~ ^[1-9][0-9]*$ ]]; then
  netuav_error "--n-uav must be an integer >= 1, got '$n_uav'"; exit 2
fi

netuav_prepare
netuav_claim_domain
if [ -z "$n_uav" ]; then
  n_uav="$(python3 -c 'import sys; from netuav_sim.graph import fleet_size; print(fleet_size(sys.argv[1]))' "$config")"
fi
# Every node's configuration, checked before any process starts.
check=("$config" --n-uav "$n_uav")
[ -n "$mode" ] && check+=(--mode "$mode")
if ! msg="$(netuav_ros2_run netuav_sim check_scenario "${check[@]}" 2>&1)"; then
  netuav_error "$(printf '%s' "$msg" | grep -v 'pybullet build time' | tail -n 1)"; exit 2
fi
out="${out:-$NETUAV_ROOT/bags/run-$(date +%Y%m%d-%H%M%S)}"
mkdir -p "$out/logs"
cp "$config" "$out/scenario.yaml"
[ -e "$out/bag" ] && { netuav_error "$out/bag exists already; choose another --out"; exit 2; }

# The graph itself (start order, liveness, stop order with the recorder last, SIGINT then
# SIGKILL, exit codes in $out/logs/NAME.exit) is netuav_sim.graph + netuav_sim.launcher, the same
# description the launch file (netuav_sim/launch/graph.launch.py) and the tests use.
launch=(--config "$config" --n-uav "$n_uav" --duration "$duration" --out "$out")
[ -n "$mode" ] && launch+=(--mode "$mode")
[ -n "$foxglove" ] && launch+=(--foxglove "$foxglove")
[ -n "$fleet" ] && launch+=(--fleet)
[ -n "$lockstep" ] && launch+=(--lockstep)
exec python3 -m netuav_sim.launcher "${launch[@]}"
