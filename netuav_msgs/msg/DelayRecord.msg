# What the delay relay (netuav_netem) did with one packet; one record per
# packet entering the relay, published on /netem/records.

uint8 DIRECTION_UPLINK=0
uint8 DIRECTION_DOWNLINK=1

# stamp: relay's ROS clock time when this record was published (at release,
# or at arrival for a dropped packet). frame_id: empty.
std_msgs/Header header

# Input topic the packet arrived on, e.g. /ground/uav1/control.
string topic

# Output topic it was (or would have been) released on, e.g. /uav1/control.
string output_topic

# UAV index, 1-based.
uint32 uav_id

# Relay's own packet counter on this input topic, +1 per packet, from 0.
uint64 seq

# DIRECTION_UPLINK (ground to UAV) or DIRECTION_DOWNLINK (UAV to ground).
uint8 direction

# Relay's ROS clock time when the packet arrived (entered the link).
builtin_interfaces/Time sent

# Delay sampled from the link's delay model, s.
float64 sampled_delay

# sent + sampled_delay, relay's ROS clock.
builtin_interfaces/Time scheduled_release

# When the relay actually republished the packet, relay's ROS clock; zero
# when dropped.
builtin_interfaces/Time actual_release

# True when the packet was not delivered (loss model, link cut, lost in the
# ns-3 channel, or still held when the relay stopped); see reason.
bool dropped

# "" when delivered; "loss" or "link_cut" when the link dropped it;
# "ns3_loss" when the ns-3 channel lost it; "shutdown" when the relay
# stopped before its release time.
string reason

# Size of the serialized packet, bytes.
uint32 size
