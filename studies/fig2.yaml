# netuav_paper's fig2 tasks, exactly as scripts/reproduce.sh runs them (same seeds, same numbers):
#   scripts/sweep.sh studies/fig2.yaml [--scheduler tcp://HOST:PORT | --local N]
# writes summary.json with reproduce.sh's keys for fig2, results.csv, report.md and plots.
name: fig2
description: >
  Fig. 2: waypoints under uplink N(0.7, 0.2) and downlink N(2.5, 0.2); every compensation method, trained (methods that learn) then tested.
experiment: fig2
config: full
seeds: 5
