# netuav_paper's fig4 tasks, exactly as scripts/reproduce.sh runs them (same seeds, same numbers):
#   scripts/sweep.sh studies/fig4.yaml [--scheduler tcp://HOST:PORT | --local N]
# writes summary.json with reproduce.sh's keys for fig4, results.csv, report.md and plots.
name: fig4
description: >
  Fig. 4: the online learner when the downlink switches from N(1.5, 0.2) to N(2.5, 0.2) after 10 iterations, paired with linear. Its reference learner (trained at 2.5 s only) is Fig. 3's online run: add fig3 to experiment for those keys.
experiment: fig4
config: full
seeds: 5
