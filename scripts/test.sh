#!/usr/bin/env bash
# Set up on first use, build every package, lint (ruff) and type-check (mypy,
# every module, the nodes included), run `colcon test` (every package, the cross-package
# tests in tests/ too: they are the package netuav_system_tests), then the
# example estimator plugin's own tests (examples/, as pip installed it), print
# `colcon test-result --verbose`, and exit non-zero if anything failed or no test ran.
#   scripts/test.sh [PYTEST_ARGS...]   extra arguments go to every package's pytest (--pytest-args)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
netuav_prepare
cd "$NETUAV_ROOT"

status=0
netuav_log "ruff"
ruff check --quiet --output-format concise . || { netuav_error "ruff found problems"; status=1; }

# mypy (14 s of one core from a fresh clone) runs beside the tests at the lowest CPU priority, on the CPU
# they leave; its report comes after theirs.
netuav_log "mypy (every module), beside the tests at nice 19"
mapfile -t modules < <(find netuav_common/netuav_common netuav_ground/netuav_ground netuav_vehicle/netuav_vehicle \
    netuav_netem/netuav_netem netuav_bag/netuav_bag netuav_sim/netuav_sim -name '*.py' | sort)
mypy_report="$(mktemp)"
nice -n 19 mypy "${modules[@]}" >"$mypy_report" 2>&1 &
mypy_pid=$!
trap 'kill "$mypy_pid" 2>/dev/null || true; rm -f "$mypy_report"' EXIT

results="$NETUAV_WS/build"
(cd "$NETUAV_WS" && colcon test-result --test-result-base build --delete-yes >/dev/null 2>&1 || true)
rm -rf "$results/netuav_integration" "$results/netuav_examples"  # netuav_integration: an older test.sh's tests/ results

netuav_log "colcon test (the packages' own tests, then tests/: real processes over DDS)"
pytest_args=()
[ $# -gt 0 ] && pytest_args=(--pytest-args "$@")
(cd "$NETUAV_WS" && colcon --log-base log test --event-handlers console_cohesion+ summary+ "${pytest_args[@]}") \
  || { netuav_error "colcon test reported failures"; status=1; }

netuav_log "examples/ (the example estimator plugin's own tests, as installed by pip)"
mkdir -p "$results/netuav_examples"
pytest examples/netuav_estimator_example/tests -p no:cacheprovider \
    --junit-xml="$results/netuav_examples/pytest.xml" || { netuav_error "examples/ reported failures"; status=1; }

netuav_log "mypy (every module)"
mypy_status=0
wait "$mypy_pid" || mypy_status=$?
cat "$mypy_report"
[ "$mypy_status" = 0 ] || { netuav_error "mypy found problems"; status=1; }

netuav_log "colcon test-result"
(cd "$NETUAV_WS" && colcon test-result --test-result-base build --verbose) || status=1

python3 "$NETUAV_ROOT/scripts/lib/junit_summary.py" "$results" || status=1
exit "$status"
