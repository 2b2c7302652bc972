# State of iajr_control/control_node (topic iajr/controller_state, at the control rate).

uint8 MODE_IDLE = 0
uint8 MODE_IDENTIFY = 1
uint8 MODE_CONTROL = 2

std_msgs/Header header
uint8 mode
# True while the RC enable switch is held (dead-man) or RC is not required.
bool enabled
# True when the control loop is running on fresh sensor data.
bool sensors_ok

# [rad/s] desired spinner speed omega_d and [rad/s] tracking error e = theta' - omega_d.
float64 omega_d
float64 tracking_error
# [%/(rad/s)] velocity gain lambda of u_v = lambda (omega_d - theta') (thesis eq 3.16).
float64 gain
# [rad/s] spinner speed estimated by the controller from encoder counts.
float64 spinner_velocity

# Parameter estimates phi_hat = [0, a2, a3, a4] (thesis eq 3.10):
# a2 [%/(rad/s)], a3 [%], a4 [%].
float64 a2
float64 a3
float64 a4

# Terms of the command in percent: feed-forward phi_hat^T f, feedback,
# spring compensator (1 - S_c) sp, their sum before saturation, and the
# duty actually published after the +/-100 % limit.
float64 u_feedforward
float64 u_feedback
float64 u_spring_compensator
float64 u_unsaturated
float64 duty
bool saturated

# [J] mechanical energy estimated from the sensors (thesis eqs 3.19-3.21, 3.29-3.31).
float64 mechanical_energy
bool in_contact
