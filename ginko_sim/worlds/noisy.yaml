# The default world with the paper's realism knobs on: Gaussian sensor noise and patches of
# loose dirt or oil where motion slips (progress varies and the robot drifts sideways).
name: noisy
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
noise:
  x: 0.01
  y: 0.01
slip_patches:
  # Oil in the corridor between A and B: the robot may barely move and slides sideways.
  - name: oil
    lower: [4.0, 1.0]
    upper: [6.0, 3.0]
    progress: [0.2, 1.0]
    drift_sigma: 0.05
  # Loose dirt above A: progress varies a little.
  - name: dirt
    lower: [1.0, 7.0]
    upper: [5.0, 9.0]
    progress: [0.6, 1.0]
    drift_sigma: 0.01
seed: 0
