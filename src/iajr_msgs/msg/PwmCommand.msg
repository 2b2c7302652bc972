# Motor command to the spinner's motor driver (topic iajr/pwm_cmd).
#
# duty is the PWM duty cycle u of the thesis in percent, -100 .. +100.
# Positive duty drives the spinner towards positive theta (counter-clockwise seen
# from the motor side); the magnitude sets the driver's PWM, the sign its
# direction pin. Receivers (sim node, hardware bridge, firmware) refuse NaN and
# infinite values and clamp to +/-100 %.
std_msgs/Header header
float64 duty
