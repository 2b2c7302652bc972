# Spring contact switch S_c of the thesis (topic iajr/contact, 100 Hz, sensor-data QoS).
# True while the spring foot touches the ground.
std_msgs/Header header
bool in_contact
