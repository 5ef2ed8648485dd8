# The lockstep clock's order to run one phase of one control tick
# (netuav_sim lockstep_clock, on /lockstep/command). See docs/lockstep.md.

uint8 PHASE_READY=0      # not a command: the participants' hello (LockstepAck only)
uint8 PHASE_STATES=1     # vehicles: measure at the tick's time, publish state and ground truth
uint8 PHASE_DOWNLINK=2   # relay: hand on the states, release the downlink packets due by the tick
uint8 PHASE_PLANS=3      # ground station: take the released observations, step, publish the plans
uint8 PHASE_UPLINK=4     # relay: hand on the plans, release the uplink packets due by the tick
uint8 PHASE_APPLY=5      # vehicles: take the released plans, apply the tick's input, step physics
uint8 PHASE_DONE=6       # every participant: the run is over (no acknowledgement)

# Control tick k and its time t_k = k * control_period: in seconds as the
# in-process simulator computes it (the cores are handed this number), and as
# the stamp of everything published in the tick (also /clock).
uint64 tick
float64 time
builtin_interfaces/Time stamp
uint8 phase

# The messages the phase must have received before it runs, in the order
# the previous phase sent them: one UAV id per message (PLANS: the
# observations the relay released; UPLINK: the plans the ground station
# published; APPLY: the plans the relay released). Empty otherwise.
uint32[] expect_uav_ids
