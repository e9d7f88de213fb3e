# A configuration of the robot: the tuple of its sensor values (GINKO paper, section 2.1).
# Published by ginko_sim on /ginko/configuration after every action step and after a reset.
std_msgs/Header header
uint64 step          # action steps executed since the simulator started
string[] names       # one name per sensor, e.g. [x, y]
float64[] values     # one value per sensor, in the order of names
uint32 episode       # incremented by every reset: configurations of two episodes never form an experience
