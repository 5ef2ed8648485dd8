# The smoke study: 3 downlink delays x 2 vehicle profiles x 2 modes x 3 seeds = 36 short tasks
# (train once, then test, 8 s episodes of the paper's step). scripts/sweep.sh studies/smoke.yaml --local 2
name: smoke
description: >
  Downlink delay mean against vehicle profile, linear compensation against the online LS-SVR,
  on short step episodes: a quick check that a study runs end to end.
base: {paper: step}
grid:
  relay.downlink.delay.mean: [0.5, 1.5, 2.5]
  vehicle.profiles: [[crazyflie_agile, crazyflie_agile], [crazyflie_sluggish, crazyflie_sluggish]]
modes: [linear, online]
seeds: 3
protocol: {episodes: 1, duration: 8.0}
metrics: [tracking_error_m, input_chattering, estimation_error_m, observation_age_mean_s]
