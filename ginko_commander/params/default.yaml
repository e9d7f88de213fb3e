# GINKO's parameters, one section per node (ROS 2 params-file format).
# scripts/ginko up --params FILE takes a file like this one; every key is a declared parameter.
ginko_sim:
  ros__parameters:
    world: default          # a world name (default, noisy, ranges, diffdrive) or a path to a world YAML
    mode: lockstep          # lockstep or realtime
    seed: 0
ginko_learner:
  ros__parameters:
    repartitioning: incremental   # complete | incremental
    consistency: active           # active | passive
    boundary: conservative        # conservative | liberal
    passive_interval: 100
    dead_band: -1.0               # -1: each sensor's noise band found from its data; >= 0 sets it
    publish_period: 0.1
ginko_planner:
  ros__parameters:
    max_depth: 24
    cost: steps                   # steps (the paper) | expected_steps (quantitative extension)
ginko_monitor:
  ros__parameters: {}
