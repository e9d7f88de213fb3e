# A command to the simulated robot (topic /ginko/action_command).
# Lock-step mode: each command executes the action for one step and yields one Configuration.
# Real-time mode: the action is held until the next command; an empty action stops the robot.
std_msgs/Header header
string action        # one of the world's actions, e.g. move_right
uint64 id            # caller's id, echoed in ExecutedAction.command_id; lock-step: resending
                     # the last command (same nonzero id and stamp) answers it again, no step
string source        # who commands: explorer, planner, human, replay, ...
