# Example parameters: ros2 run ginko_sim sim_node --ros-args --params-file config/sim.yaml
ginko_sim:
  ros__parameters:
    world: default          # a shipped world's name or a path to a world file
    mode: lockstep          # lockstep | realtime
    rate_hz: 10.0           # realtime mode: action steps per second
    step_size: 0.0          # 0: the world's step size
    seed: -1                # -1: the world's seed
    noise_scale: 1.0        # multiplies every sensor noise sigma of the world
    frame_id: world
    publish_markers: true
    marker_rate_hz: 10.0    # robot marker rate; 0: with every configuration
