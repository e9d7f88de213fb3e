# The default world's geometry seen through six sensors: the robot's x and y and four range
# sensors reading the free distance from the robot's edge to the nearest wall or obstacle.
name: ranges
room:
  lower: [0.0, 0.0]
  upper: [10.0, 10.0]
obstacles:
  - name: A
    lower: [3.0, 0.0]
    upper: [4.0, 6.0]
  - name: B
    lower: [6.0, 4.0]
    upper: [7.0, 10.0]
robot:
  radius: 0.25
  start: [1.0, 1.0]
step_size: 0.2
actions:
  move_left: {axis: x, sign: -1}
  move_right: {axis: x, sign: 1}
  move_up: {axis: y, sign: 1}
  move_down: {axis: y, sign: -1}
sensors:
  - {name: x, type: position, axis: x}
  - {name: y, type: position, axis: y}
  - {name: range_east, type: range, direction: '+x'}
  - {name: range_west, type: range, direction: '-x'}
  - {name: range_north, type: range, direction: '+y'}
  - {name: range_south, type: range, direction: '-y'}
seed: 0
