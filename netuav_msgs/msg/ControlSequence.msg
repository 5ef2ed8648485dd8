# Planned inputs for one UAV, published by netuav_ground at f_l on
# /ground/uav<id>/control; the delay relay forwards it to /uav<id>/control
# after the uplink delay.

# stamp: ROS clock time at which the ground station computed this plan
# (time step k, ground side). The vehicle's buffer measures the uplink delay
# against it. frame_id: "world".
std_msgs/Header header

# UAV index, 1-based.
uint32 uav_id

# Counter of sequences sent to this UAV, +1 per MPC step, from 0.
uint64 seq

# Control period 1/f_l the plan was computed for, s.
float64 control_period

# The Nu planned inputs u(k+j-1|k), j = 1..Nu, dimensionless, |u| <= 1.
# inputs_x[j-1] and inputs_y[j-1] are the x and y components of element j.
float64[] inputs_x
float64[] inputs_y

# The reference r(k+i), i = 1..Np, the plan was computed for, world frame, m.
float64[] reference_x
float64[] reference_y
