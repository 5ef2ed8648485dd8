# step.yaml's task over an ns-3 802.11 channel instead of drawn delays: the
# ground station is an ad hoc 802.11g peer 30 m from the UAVs' start; every
# state and plan is a packet of its serialized size, sent from the sender's
# position at its send time, and delayed or lost as ns-3 decides (ideal rate
# control, log-distance path loss with exponent 3, Rayleigh fading, 16 dBm).
# Everything ns3.* can set: netuav_netem/netuav_netem/ns3_channel.py; what the
# model leaves out: docs/ns3.md, "Parameters" ("What it does not").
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
    learner:
      episode_length: 20.0
    reference:
      type: step
      target: [2.0, -2.0]
/**/vehicle:
  ros__parameters:
    profiles: [crazyflie_agile, crazyflie_sluggish]
    altitude: 1.0
/**/delay_relay:
  ros__parameters:
    uplink:
      delay: {type: ns3}
    downlink:
      delay: {type: ns3}
    ns3:
      standard: "80211g"
      rate_control: ideal
      propagation: log_distance
      path_loss_exponent: 3.0
      fading: nakagami
      nakagami_m: 1.0
      tx_power_dbm: 16.0
      ground_role: adhoc
      ground_position: [-30.0, 0.0, 1.5]
/simulation:
  ros__parameters:
    duration: 60.0
    episodes: 1
