# Raw sensor frame as the robot's microcontroller reported it (topic iajr/raw_sensors,
# sensor-data QoS, every sensor frame). Published by iajr_sim/sim_node and
# iajr_hw_bridge/bridge_node from the same frame as iajr/encoder, iajr/ir_range and
# iajr/contact (same stamp). For bring-up and logging: IR calibration on the raw signal
# (thesis 5.2), battery voltage, RC wiring, the duty actually applied at the driver.
# Controllers use the SI topics.
std_msgs/Header header
# [us] device timestamp (unwrapped) and frame counter
uint64 device_time_us
uint16 seq
# quadrature count within the revolution, revolution counter, index seen (see EncoderReading)
int32 encoder_count
int32 revolutions
bool index_seen
# Sharp IR output, raw ADC counts (12 bit on the Due); eq 5.1: distance = b + m / ir_adc
uint16 ir_adc
bool contact
# [mV] battery voltage
uint16 battery_mv
# [us] RC receiver pulse widths (FlySky FS-R6B channels 1-6), 0 = no valid pulse
uint16[6] rc_us
# [%] duty at the motor driver (after the firmware's watchdog and clamping)
float64 duty_applied
# the last command lapsed (output forced to 0 %) / a non-finite command was refused
bool watchdog_tripped
bool command_fault
