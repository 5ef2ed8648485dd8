# netuav_paper's fig3 tasks, exactly as scripts/reproduce.sh runs them (same seeds, same numbers):
#   scripts/sweep.sh studies/fig3.yaml [--scheduler tcp://HOST:PORT | --local N]
# writes summary.json with reproduce.sh's keys for fig3, results.csv, report.md and plots.
name: fig3
description: >
  Fig. 3: batch against online LS-SVR on the step, 18 training iterations, with linear and oracle for reference.
experiment: fig3
config: full
seeds: 5
