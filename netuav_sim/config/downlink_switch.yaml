# Adaptation scenario (paper Fig. 4): the downlink delay switches from
# N(1.5, 0.2) to N(2.5, 0.2) (mean, VARIANCE) at t = 60 s; online LS-SVR.
/**:
  ros__parameters:
    n_uav: 2
    control_period: 0.1
    planning_gain: 0.05
    seed: 1
    initial_positions: [0.0, 0.0, 0.0, 0.0]  # every UAV's start (x, y), m: the vehicles' and the ground station's
/**/ground_station:
  ros__parameters:
    compensation: online
    planner_state: reference  # feed back each UAV's trajectory reference x* (the default), or its position
    mpc:
      horizon: 20
      control_horizon: 20
      q_weight: 2.0
      r_weight: 10.0
      state_bound: 10.0
      input_bound: 1.0
    estimator:   # the online LS-SVR's own settings (estimator.<key>)
      c: 10.0
      length_scale: 1.0
      budget: 3000
      train_every_step: true   # online: learn every pair as it arrives (the paper)
    learner:
      episode_length: 20.0
    reference:
      type: step
      target: [2.0, -2.0]
/**/vehicle:
  ros__parameters:
    profiles: [crazyflie_agile, crazyflie_sluggish]
    altitude: 1.0
    # tracking: smoothed (the default): a jerk-limited smoother shapes the planned
    # velocity into the reference the position controller tracks; mismatched: the
    # planning model's setpoint, handed over as a fixed position.
/**/delay_relay:
  ros__parameters:
    uplink:
      delay: {type: gaussian, mean: 0.7, variance: 0.2}
    downlink:
      delay:
        type: schedule
        start: [0.0, 60.0]
        mean: [1.5, 2.5]
        variance: [0.2, 0.2]
/simulation:
  ros__parameters:
    duration: 120.0
    episodes: 1
