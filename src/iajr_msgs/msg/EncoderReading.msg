# Spinner shaft encoder reading. Published by iajr_sim/sim_node and by
# iajr_hw_bridge/bridge_node alike (topic iajr/encoder, 100 Hz, sensor-data QoS).
#
# Angles follow the thesis: theta is the spinner angle measured from hanging
# straight down, positive counter-clockwise seen from the motor side. The encoder
# only sees theta_hat = theta - delta_theta (its mounting offset); the
# identification absorbs delta_theta in its sin/cos terms (thesis eq 3.2).

std_msgs/Header header

# Raw quadrature count within the current revolution, 0 .. counts_per_rev-1.
# Referenced to the index pulse once index_seen is true.
int32 count
# Signed revolution counter: +1 each time count wraps upwards, -1 downwards.
int32 revolutions
# Quadrature counts per shaft revolution (4 x encoder lines: 4096 for 1024 lines).
uint32 counts_per_rev
# True once the index pulse has been seen since start-up (count is then absolute).
bool index_seen

# [rad] Unwrapped encoder angle theta_hat = 2*pi*(revolutions + count/counts_per_rev).
float64 angle
# [rad/s] Angular velocity estimated by the publisher from successive counts
# (backward difference over the publish period). Controllers may estimate their own.
float64 angular_velocity
