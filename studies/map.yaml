# netuav_paper's map tasks, exactly as scripts/reproduce.sh runs them (same seeds, same numbers):
#   scripts/sweep.sh studies/map.yaml [--scheduler tcp://HOST:PORT | --local N]
# writes summary.json with reproduce.sh's keys for map, results.csv, report.md and plots.
name: map
description: >
  The learning map: gap closed per planner state, vehicles (each profile, or the mismatched pair) and downlink delay mean, every method (the first 3 seeds).
experiment: map
config: full
seeds: 5
