#!/usr/bin/env bash
# Run the ROS 2 node graph of one scenario and record it:
#   scripts/run_graph.sh [--config FILE] [--n-uav N] [--duration S] [--out DIR]
#                        [--mode METHOD]  (installed methods: check_scenario --list-estimators)
# Starts the recorder, the delay relay, one vehicle per UAV and the ground
# station, each with `ros2 run` (or the project's stand-in), waits for the
# duration, stops them in order (recorder last) and prints where the bag is.
# Ctrl-C at any time stops everything the same way and leaves a valid bag.
# --foxglove [PORT] also starts the Foxglove bridge (netuav_bag foxglove_bridge)
# on ws://127.0.0.1:PORT (default 8765) to watch the run live in the Foxglove app.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"

config="$NETUAV_ROOT/netuav_sim/config/step.yaml"
n_uav=""
duration=30
out=""
mode=""
foxglove=""
usage() { sed -n '2,10p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
  case "$1" in
    --config) config="$2"; shift 2 ;;
    --n-uav) n_uav="$2"; shift 2 ;;
    --duration) duration="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --mode) mode="$2"; shift 2 ;;
    --foxglove)
      if [[ "${2:-}" =~ ^[0-9]+$ ]]; then foxglove="$2"; shift 2; else foxglove=8765; shift; fi ;;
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
  n_uav="$(python3 -c 'import sys, yaml; d = yaml.safe_load(open(sys.argv[1])); print(d.get("/**", {}).get("ros__parameters", {}).get("n_uav", 2))' "$config")"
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

common=(--ros-args --params-file "$config" -p "n_uav:=$n_uav")
pids=()   # in start order
names=()
start() {  # start NAME PKG EXE ARGS...: own process group, log to $out/logs/NAME.log
  local name="$1"; shift
  setsid "$NETUAV_ROOT/scripts/bin/netuav_ros2_run" "$@" >"$out/logs/$name.log" 2>&1 &
  pids+=("$!"); names+=("$name")
}
# Each node's output goes to $out/logs/NAME.log and its exit code to $out/logs/NAME.exit;
# at the end the script fails (exit 1) if a node did not exit 0.
stop_one() {  # stop_one INDEX: SIGINT its group, SIGKILL after 10 s; exit code to $out/logs/NAME.exit
  local pid="${pids[$1]}" i rc=0
  if kill -0 "$pid" 2>/dev/null; then
    kill -INT -- "-$pid" 2>/dev/null || true
    for i in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    if kill -0 "$pid" 2>/dev/null; then
      netuav_log "${names[$1]} did not stop on SIGINT; killing it"
      kill -KILL -- "-$pid" 2>/dev/null || true
    fi
  fi
  wait "$pid" 2>/dev/null || rc=$?
  echo "$rc" >"$out/logs/${names[$1]}.exit"
}
stopped=0
stop_all() {  # ground station first, recorder (index 0) last
  [ "$stopped" = 1 ] && return; stopped=1
  local i
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do stop_one "$i"; done
}
trap 'netuav_log "interrupted: stopping the graph"; stop_all; echo "bag: $out/bag"; exit 130' INT TERM
trap 'stop_all' EXIT

netuav_log "scenario $(basename "$config"): $n_uav UAVs for ${duration}s${mode:+, compensation $mode}, ROS_DOMAIN_ID=$ROS_DOMAIN_ID; logs in $out/logs"
start recorder netuav_bag recorder --ros-args -p "output:=$out/bag"
if [ -n "$foxglove" ]; then  # stopped just before the recorder
  start foxglove_bridge netuav_bag foxglove_bridge --ros-args -p "port:=$foxglove"
  netuav_log "Foxglove: open ws://127.0.0.1:$foxglove in the app (layout: netuav_bag/config/foxglove_layout.json)"
fi
sleep 1
start delay_relay netuav_netem delay_relay "${common[@]}"
# The relay is ready once it logs its links (an ns3 link first imports ns-3: 10-30 s).
for _ in $(seq 1200); do
  grep -q "relaying" "$out/logs/delay_relay.log" 2>/dev/null && break
  kill -0 "${pids[-1]}" 2>/dev/null || break
  sleep 0.1
done
for ((i = 1; i <= n_uav; i++)); do
  start "vehicle_uav$i" netuav_vehicle vehicle "${common[@]}" -r "__ns:=/uav$i" -p "uav_id:=$i"
done
ground_args=("${common[@]}")
# A node-specific rule: a plain -p would lose to the file's /ground_station section.
[ -n "$mode" ] && ground_args+=(-p "ground_station:compensation:=$mode")
start ground_station netuav_ground ground_station "${ground_args[@]}"

end=$(( $(date +%s) + ${duration%.*} ))
while [ "$(date +%s)" -lt "$end" ]; do
  for i in "${!pids[@]}"; do
    if ! kill -0 "${pids[$i]}" 2>/dev/null; then
      netuav_error "${names[$i]} exited early; its log: $out/logs/${names[$i]}.log"
      tail -5 "$out/logs/${names[$i]}.log" >&2 || true
      stop_all; exit 1
    fi
  done
  sleep 0.5
done
stop_all
echo "bag: $out/bag"
failed=()
for name in "${names[@]}"; do
  [ "$(cat "$out/logs/$name.exit")" = 0 ] || failed+=("$name (exit $(cat "$out/logs/$name.exit"))")
done
if [ ${#failed[@]} -gt 0 ]; then
  netuav_error "not every node stopped cleanly: ${failed[*]}; logs in $out/logs"; exit 1
fi
