# GINKO cannot plan and asks a human for help (latched topic /ginko/assistance/request).
# Answer with the service /ginko/assist (ginko_msgs/srv/Assist) giving actions to try.
std_msgs/Header header
uint64 request_id
float64[] configuration
float64[] goal_lower
float64[] goal_upper
string[] actions          # the actions the robot has
string reason
