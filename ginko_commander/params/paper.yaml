# The `paper` profile: GINKO as the paper describes it, every addition of ours off
# (ROS 2 params-file format; scripts/ginko run|up|relearn|report|ablation --profile paper).
# docs/paper-profile.md gives the value taken for every choice the paper leaves open.
ginko_sim:
  ros__parameters:
    world: default
    mode: lockstep
    seed: 0
ginko_learner:
  ros__parameters:
    repartitioning: incremental   # the paper names both; its experiment does not say which
    consistency: active
    boundary: conservative
    passive_interval: 100
    dead_band: 1.0e-06
    significance: fixed           # the paper's fixed confidence factor t_alpha
    t_alpha: 1.0                  # open in the paper: one standard error (docs/paper-profile.md)
    split_ranking: dissimilarity  # splits ranked by d itself
    publish_period: 0.1
ginko_planner:
  ros__parameters:
    max_depth: 24
    cost: steps                   # fewest plan steps (the paper names no cost)
    oqb: paper                    # the region intersected with the goal's extension
    optimistic: false             # plans on the model only
    clearance: false              # no clearance margin
    probe_share: 0.0              # exploring is the random wander alone
    novelty: 0.0
    follow_obstacles: false
    max_hold: 10                  # the wander's holds, as the experiment's explorer
ginko_monitor:
  ros__parameters: {}
