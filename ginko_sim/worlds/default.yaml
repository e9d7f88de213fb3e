# The GINKO paper's experiment (section 5): a 2-DOF disc robot in a 10 m x 10 m room with two
# rectangular obstacles. This geometry is a user-facing contract: tests and the README rely on it.
# To reach [8, 9.5] x [8, 9.5] from the start the robot must go up past A, right to B, down
# between them, right under B, and up.
name: default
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
seed: 0
