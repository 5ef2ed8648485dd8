#!/usr/bin/env bash
# Run a study (a parameter sweep, studies/*.yaml) on Dask distributed:
#   scripts/sweep.sh STUDY.yaml [--out DIR] [--scheduler tcp://HOST:PORT | --local N] [--resume] [--no-plots]
# Without --scheduler a local cluster of N worker processes (default: one per core).
# Writes DIR/results.csv and DIR/tasks/*.json as tasks finish, then report.md and plots
# (default DIR results/sweeps/<study name>). Ctrl-C leaves DIR resumable with --resume.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
netuav_prepare
exec "$NETUAV_ROOT/scripts/bin/netuav_ros2_run" netuav_paper sweep "$@"
