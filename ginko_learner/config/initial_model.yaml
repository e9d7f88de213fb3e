# GINKO's deliberately inadequate initial model for the default 2-DOF world (paper, section 5).
# Each action gets one characteristic region covering all of configuration space with its
# nominal behaviour: the sign of each sensor's change (1 increasing, -1 decreasing, 0 constant).
# Sensors not named for an action are constant. Nothing says that obstacles stop the robot:
# GINKO has to learn that.
sensors: [x, y]
actions:
  move_right: {x: 1}
  move_left: {x: -1}
  move_up: {y: 1}
  move_down: {y: -1}
