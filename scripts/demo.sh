#!/usr/bin/env bash
# The main job: set up on first use, run the node graph on the default
# scenario (two UAVs with the two profiles, step to (2, -2), uplink
# N(0.7, 0.2) and downlink N(2.5, 0.2) in the paper's mean/variance notation,
# online LS-SVR compensation), record it, and print the results from the bag.
#   scripts/demo.sh [--duration S] [--out DIR] [--config F] [--foxglove [PORT]] [--lockstep]
# --config: another scenario (e.g. netuav_sim/config/ns3_step.yaml);
# --foxglove: watch it live in the Foxglove app on ws://127.0.0.1:PORT (8765);
# --lockstep: on simulated time, every tick acknowledged: numbers that do not depend on the
#   machine, equal to the in-process simulator's (scripts/rerun.sh BAG prints the difference).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
duration=60
config="$NETUAV_ROOT/netuav_sim/config/step.yaml"
live=()
clock=()
out="$NETUAV_ROOT/results/demo-$(date +%Y%m%d-%H%M%S)"
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) duration="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --config) config="$2"; shift 2 ;;
    --foxglove)
      if [[ "${2:-}" =~ ^[0-9]+$ ]]; then live=(--foxglove "$2"); shift 2; else live=(--foxglove); shift; fi ;;
    --lockstep) clock=(--lockstep); shift ;;
    -h|--help) sed -n '2,10p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) netuav_error "unknown option $1"; exit 2 ;;
  esac
done
netuav_prepare
"$NETUAV_ROOT/scripts/run_graph.sh" --config "$config" \
  --duration "$duration" --out "$out" "${live[@]}" "${clock[@]}"
echo
netuav_ros2_run netuav_sim evaluate_bag "$out/bag" --out "$out"
# A bag the recorder could not finish (e.g. the disk filled): say so under the results, which cover only what it kept.
incomplete="$(python3 -c 'import sys; from netuav_sim.launcher import bag_incomplete; from pathlib import Path
print(bag_incomplete(Path(sys.argv[1])) or "")' "$out/bag")"
if [ -n "$incomplete" ]; then printf 'netuav: warning: bag incomplete: %s; the results above cover what it kept\n' "$incomplete" >&2; fi
