# What the simulator did with an ActionCommand (topic /ginko/executed_action).
# On success the action moved the robot from configuration step-1 to configuration step.
std_msgs/Header header
uint64 step          # step of the Configuration the action produced
uint32 episode
string action
uint64 command_id    # ActionCommand.id
string source        # ActionCommand.source
bool success         # false: the command was rejected and nothing moved
string message       # why it was rejected
