#!/usr/bin/env bash
# Reproduce the paper's Figs. 1-4 on the in-process simulator:
#   scripts/reproduce.sh [--quick] [--seeds N] [--out DIR] [--jobs J] [--only fig1,fig2,fig3,fig4]
# Several seeds (default 5) on a local Dask cluster (netuav_paper.sweep); writes summary.json, the
# plots and report.md to DIR (default results/). --quick is the smoke test.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
netuav_prepare
netuav_ros2_run netuav_paper reproduce "$@"
