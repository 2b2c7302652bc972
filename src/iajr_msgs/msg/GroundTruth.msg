# Simulator ground truth (topic iajr/ground_truth, sim node only, for evaluation).
# Never available on hardware: controllers must not subscribe to it.

std_msgs/Header header
# fixed_pivot | basketball | tapping
string robot
# Hybrid mode: "contact" / "flight" (basketball), "stuck_contact", "stuck_free",
# "sliding_contact", "sliding_free" (tapping), "fixed" (fixed pivot).
string mode

# Generalised coordinates and velocities, named (SI units: m, rad, m/s, rad/s).
string[] coordinate_names
float64[] position
float64[] velocity

# [rad], [rad/s] true spinner angle theta (from hanging down) and speed.
float64 spinner_angle
float64 spinner_velocity
# [m] basketball: main-body height y_m; tapping: spring-attachment height.
float64 body_height
# [m] spring-foot clearance above the ground (negative = spring compressed).
float64 foot_clearance
# [m] height of the centre of mass above its static-equilibrium value.
float64 com_height
# [m] tapping robot: forward position X_m of the back pivot; [rad] body tilt psi.
float64 body_x
float64 body_tilt
# [J] total mechanical energy; [N m] motor torque on the spinner; [%] duty applied.
float64 mechanical_energy
float64 motor_torque
float64 duty_applied
bool in_contact
