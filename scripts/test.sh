#!/usr/bin/env bash
# The test suite, in tiers (CONTRIBUTING.md, "Tests"):
#   unit         each package's own test/ (and the example plugin's tests/): ROS-free cores and in-process
#                ROS objects, no node processes; all of them in under a minute;
#   integration  tests/: nodes in one process or as processes, checking behaviour;
#   system       tests/: a handful of real graph runs (the shared recorded run, SIGINT and restarts,
#                the fault matrix, the fleets), checking behaviour, never rates or latencies;
#   performance and soak are not here: scripts/bench.sh and scripts/soak.sh own every threshold on
#                rates, deadline misses, lateness and memory.
#
#   scripts/test.sh [PYTEST_ARGS...]   unit + integration + system (what CI runs, .ci/run): set up on
#       first use, build every package, lint (ruff) and type-check (mypy, every module, the nodes
#       included), run `colcon test` (every package, then tests/ as the package
#       netuav_system_tests), the example estimator plugin's tests, print `colcon test-result --verbose`, and exit non-zero if anything
#       failed or no test ran. PYTEST_ARGS go to every package's pytest (--pytest-args).
#   scripts/test.sh --unit [PYTEST_ARGS...]   the unit tier only: pytest over each package's test/, two
#       packages at a time (no colcon test, no lint), one summary line; exit non-zero if anything failed.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
unit=""
if [ "${1:-}" = --unit ]; then unit=1; shift; fi
netuav_prepare
cd "$NETUAV_ROOT"

if [ -n "$unit" ]; then
  # One pytest per package, in its own directory (each has its own conftest.py and pytest.ini), two at
  # a time (two cores), the longest first: netuav_paper and netuav_sim on their pytest.ini's two workers
  # (an ns-3 import on one), the others in one process each (-n 0). Each one's output is printed whole.
  results="$(mktemp -d)"
  trap 'rm -rf "$results"' EXIT
  started=$SECONDS
  for pkg in netuav_paper netuav_sim netuav_bag netuav_netem netuav_ground netuav_vehicle netuav_common netuav_testing netuav_msgs \
      examples/netuav_estimator_example; do
    dir="$pkg/test"; [ -d "$dir" ] || dir="$pkg/tests"
    name="$(basename "$pkg")"
    while [ "$(jobs -pr | wc -l)" -ge 2 ]; do wait -n || true; done
    workers=(-n 0); case "$pkg" in netuav_paper|netuav_sim) workers=();; esac
    (cd "$pkg" && python3 -m pytest -q "${workers[@]}" -p no:cacheprovider "$(basename "$dir")" \
        --junit-xml="$results/$name.xml" "$@" >"$results/$name.log" 2>&1; echo $? >"$results/$name.rc") &
  done
  wait
  status=0
  for rc in "$results"/*.rc; do
    name="$(basename "$rc" .rc)"
    netuav_log "unit: $name"
    cat "$results/$name.log"
    [ "$(cat "$rc")" = 0 ] || { netuav_error "$name's unit tests reported failures"; status=1; }
  done
  netuav_log "unit tier: $((SECONDS - started)) s"
  python3 "$NETUAV_ROOT/scripts/lib/junit_summary.py" "$results" || status=1
  exit "$status"
fi

status=0
netuav_log "ruff"
ruff check --quiet --output-format concise . || { netuav_error "ruff found problems"; status=1; }

# mypy (14 s of one core from a fresh clone) runs beside the tests at the lowest CPU priority, on the CPU
# they leave; its report comes after theirs.
netuav_log "mypy (every module), beside the tests at nice 19"
python_dirs=()
for pkg in "${NETUAV_PACKAGES[@]}"; do  # every package's Python (netuav_msgs has none in its sources)
  if [ -d "$pkg/$pkg" ]; then python_dirs+=("$pkg/$pkg"); fi
done
mapfile -t modules < <(find "${python_dirs[@]}" -name '*.py' | sort)
mypy_report="$(mktemp)"
nice -n 19 mypy "${modules[@]}" >"$mypy_report" 2>&1 &
mypy_pid=$!
trap 'kill "$mypy_pid" 2>/dev/null || true; rm -f "$mypy_report"' EXIT

results="$NETUAV_WS/build"
(cd "$NETUAV_WS" && colcon test-result --test-result-base build --delete-yes >/dev/null 2>&1 || true)
rm -rf "$results/netuav_integration" "$results/netuav_examples"  # netuav_integration: an older test.sh's tests/ results

# The packages' own tests first, then tests/ (the package netuav_system_tests: real processes over
# DDS) alone: its graph runs record what the nodes publish, and a recorder starved of CPU by neighbours
# loses messages that reliable keep-last writers overwrite (measured: two fresh-clone runs with tests/
# beside the unit tests lost one recorded message each). Each colcon prints a package's output whole
# when it ends; their logs go to log/ and log/system_tests/.
netuav_log "colcon test: the packages' own tests"
pytest_args=()
[ $# -gt 0 ] && pytest_args=(--pytest-args "$@")
(cd "$NETUAV_WS" && colcon --log-base log test --packages-skip netuav_system_tests \
    --event-handlers console_cohesion+ summary+ "${pytest_args[@]}") \
  || { netuav_error "colcon test reported failures (the packages' own tests)"; status=1; }

netuav_log "examples/ (the example estimator plugin's own tests, as installed by pip)"
mkdir -p "$results/netuav_examples"
pytest examples/netuav_estimator_example/tests -p no:cacheprovider \
    --junit-xml="$results/netuav_examples/pytest.xml" || { netuav_error "examples/ reported failures"; status=1; }

netuav_log "colcon test: tests/ (netuav_system_tests: real processes over DDS)"
(cd "$NETUAV_WS" && colcon --log-base log/system_tests test --packages-select netuav_system_tests \
    --event-handlers console_cohesion+ summary+ "${pytest_args[@]}") \
  || { netuav_error "colcon test reported failures (tests/)"; status=1; }

netuav_log "mypy (every module)"
mypy_status=0
wait "$mypy_pid" || mypy_status=$?
cat "$mypy_report"
[ "$mypy_status" = 0 ] || { netuav_error "mypy found problems"; status=1; }

netuav_log "colcon test-result"
(cd "$NETUAV_WS" && colcon test-result --test-result-base build --verbose) || status=1

python3 "$NETUAV_ROOT/scripts/lib/junit_summary.py" "$results" || status=1
exit "$status"
