# Initial model for a world whose robot also senses the free range to the nearest obstacle or
# wall in each compass direction. Moving right increases x, shortens the range ahead (east) and
# lengthens the range behind (west); the other actions likewise. As in the paper, nothing says
# that obstacles stop the robot.
sensors: [x, y, range_east, range_west, range_north, range_south]
actions:
  move_right: {x: 1, range_east: -1, range_west: 1}
  move_left: {x: -1, range_east: 1, range_west: -1}
  move_up: {y: 1, range_north: -1, range_south: 1}
  move_down: {y: -1, range_north: 1, range_south: -1}
