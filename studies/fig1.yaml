# netuav_paper's fig1 tasks, exactly as scripts/reproduce.sh runs them (same seeds, same numbers):
#   scripts/sweep.sh studies/fig1.yaml [--scheduler tcp://HOST:PORT | --local N]
# writes summary.json with reproduce.sh's keys for fig1, results.csv, report.md and plots.
name: fig1
description: >
  Fig. 1: the step under uplink delay N(mean, 0.2) (mean 0, 0.5, 1, 1.5 s), no downlink delay, for the default and the mismatched vehicles.
experiment: fig1
config: full
seeds: 5
