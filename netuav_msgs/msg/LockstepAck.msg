# A participant finished one phase of one lockstep tick (on /lockstep/ack).

# Fully qualified name of the node (a fleet process: its first vehicle's),
# used to name a participant that stops answering.
string node

uint8 ROLE_VEHICLES=0
uint8 ROLE_RELAY=1
uint8 ROLE_GROUND=2
uint8 ROLE_OBSERVER=3    # a recorder: runs no phase; the first tick waits for it (see verified)
uint8 role

# The tick and the phase acknowledged (LockstepCommand.PHASE_*); PHASE_READY
# with tick 0: the participant is up and matched (sent until the first command).
uint64 tick
uint8 phase

# READY, STATES and APPLY from vehicles: the UAVs this participant runs.
# DOWNLINK, PLANS and UPLINK: one UAV id per message sent in this phase, in
# sending order (the next phase waits for exactly these).
uint32[] uav_ids

# Wall time the participant worked on this phase, s (not counting waiting
# for messages): the clock subtracts it to measure the barrier's own cost.
float64 work_s

# READY only: the fewest readers matched by any of the participant's data
# writers on the loop (vehicles: state; relay: its outputs; ground station:
# control). Tick 0 waits until it is 1 + the number of observers: the next
# node on the loop and every recorder.
uint32 readers

# OBSERVER hellos only: the participants every one of whose recorded topics
# the observer has subscribed and matched (the clock starts when that is all).
string[] verified
