# The state one UAV measured of itself, published by netuav_vehicle at f_l.
# Vehicle-side topic /uav<id>/state; the delay relay forwards it to the ground
# station as /ground/uav<id>/state after the downlink delay.

# stamp: ROS clock time at which the UAV measured this state (vehicle side).
# frame_id: "world" (ENU, REP-103).
std_msgs/Header header

# UAV index, 1-based; matches the /uav<id> namespace.
uint32 uav_id

# Counter of state messages from this UAV, +1 per message, from 0 at start.
uint64 seq

# Position of the body origin in the world frame, m.
geometry_msgs/Point position

# The trajectory reference x*(k) the UAV's position controller tracks at this
# stamp (its smoother's output from the planned inputs), world frame, m: the
# state the planner's model x(k+1) = x(k) + v u(k) describes
# (ground_station planner_state: reference).
geometry_msgs/Point reference

# Attitude as roll, pitch, yaw (x, y, z fields), rad, body frame w.r.t. world.
geometry_msgs/Vector3 attitude

# Linear velocity in the world frame, m/s.
geometry_msgs/Vector3 velocity

# The planar planning input u (dimensionless, |u| <= 1 per axis) the UAV
# applied at this control tick; its position setpoint moved by v * u.
float64[2] applied_input

# 1-based index of the element taken from the buffered ControlSequence, that
# is round(f_l * tau_u) + 1; 0 when no element was usable.
uint32 buffer_index

# Uplink delay tau_u of the buffered sequence at this tick, s (now minus the
# sequence's stamp); 0 when there is no sequence.
float64 uplink_delay

# True when the buffer ran out (or never received a sequence) and the UAV
# holds its position instead of following the plan.
bool failsafe
