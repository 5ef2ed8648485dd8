# One record per ground-station control step, published on
# /ground/diagnostics.

# stamp: ground station's ROS clock time of this control step (time step k).
# frame_id: "world" (the estimates below are in it).
std_msgs/Header header

# Control step counter k, from 0.
uint64 step

# OSQP status string of this step's solve, e.g. "solved"; "fallback" when the
# documented fallback (previous plan shifted) was sent instead.
string mpc_status

# Wall time of the MPC step (vector updates and solve), ms.
float64 solve_time_ms

# OSQP iterations of this step's solve.
uint32 mpc_iterations

# Compensation method: "none", "linear", "batch", "online", "oracle", a
# baseline ("model_predictor", "gp_residual") or an installed plugin's name.
string compensation_mode

# Training samples the learners hold now, summed over UAVs.
uint32 learner_samples

# ROS clock time of the last learner update; zero before the first.
builtin_interfaces/Time learner_last_update

# Wall time the last learner update took, ms.
float64 learner_update_time_ms

# Per UAV, same order in each array: its id, the state estimate x_hat(k)
# (world frame, m), the age of its newest observation (now minus the
# observation's measurement stamp, s), and whether it was in the MPC this
# step (false when its states are stale).
uint32[] uav_ids
float64[] estimate_x
float64[] estimate_y
float64[] observation_age
bool[] active

# Messages dropped by input validation since start (all reasons).
uint64 rejected_messages

# Control steps (summed over UAVs) whose estimate the compensation method
# failed to give (it raised, or returned a non-finite value or a wrong shape)
# and linear compensation replaced, since start.
uint64 estimator_fallbacks
